"""CLI handler for ``python -m tdbn stale``: the result files a config change left behind.

    python -m tdbn stale [--configfile config.yaml overlays/x.yaml] [--remove]

Lists every file under ``results/`` built with other settings than the config's
(:func:`tdbn.experiments.cells.stale_artefacts`); ``--remove`` deletes them, so that the
next ``snakemake`` rebuilds them and what reads them.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

__all__ = ["add_stale", "run_stale"]


def add_stale(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "stale", help="list (or --remove) the result files built with other settings than the config's",
        description="Compare every HDF5 artefact's stored settings_sha256 with the config's stage key.")
    p.add_argument("--configfile", nargs="+", default=["config.yaml"],
                   help="config.yaml and overlays, as given to snakemake (default config.yaml)")
    p.add_argument("--directory", default=".", help="the project folder holding results/ (default .)")
    p.add_argument("--remove", action="store_true", help="delete the stale files")
    p.set_defaults(func=run_stale)
    return p


def run_stale(args: argparse.Namespace) -> int:
    from tdbn.errors import ArtifactError
    from tdbn.experiments.cells import stale_artefacts
    from tdbn.experiments.config import load_config_files
    from tdbn.experiments.studies import all_sections

    sections = all_sections(load_config_files(args.configfile))
    if not Path(args.directory, "results").is_dir():
        raise ArtifactError(f"--directory {args.directory}: no results/ folder here; give the project folder")
    stale = stale_artefacts(sections, args.directory)
    for path, why in sorted(stale.items()):
        print(f"{path}: {why}")
        if args.remove and path.is_dir():  # a metrics folder
            shutil.rmtree(path)
        elif args.remove:
            path.unlink()
    if not stale:
        print("no stale result files: every artefact present matches the config")
    elif args.remove:
        print(f"removed {len(stale)} stale result files; `snakemake` rebuilds them")
    else:
        print(f"{len(stale)} stale result files; `python -m tdbn stale --remove` deletes them, "
              "then `snakemake` rebuilds them")
    return 0
