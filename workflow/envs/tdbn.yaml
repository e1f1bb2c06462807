# Software environment of every rule (for `snakemake --use-conda`); the pins match
# pyproject.toml, where they are explained.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
