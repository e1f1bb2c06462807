# Snakemake profile for one machine: `snakemake --profile profiles/local [targets]`, the
# resources of profiles/slurm (tests/test_slurm.py checks they agree) on every local core.
cores: all
default-resources:
  mem_mb: 768
  runtime: 15
set-resources:
  train_rbm:
    runtime: 20
  train_crbm:
    runtime: 30
  animate:
    mem_mb: 2048
  export_motion:
    runtime: 10
