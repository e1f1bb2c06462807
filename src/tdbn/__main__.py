from tdbn.cli import main

raise SystemExit(main())
