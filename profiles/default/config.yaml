# The workflow profile Snakemake loads by itself (beside --profile profiles/local or
# profiles/slurm): the scheduler's rate-limit timer every 10 s instead of every second,
# at the default rate of 100 jobs a second (see the Snakefile's end for why).
max-jobs-per-timespan: 1000/10s
