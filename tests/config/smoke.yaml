# Smoke overlay: `snakemake --configfile config.yaml tests/config/smoke.yaml` runs the
# default experiments with few epochs and short scenarios, so the whole DAG runs in CI
# in well under 3 minutes. Its numbers mean nothing; the tests check the contract
# (files, datasets, shapes, dtypes, provenance) and reproducibility.
defaults:
  rbm: {epochs: 20}
  crbm: {epochs: 5}
# an experiment's own epochs beat the defaults: walk, walk_root and walk_run set their RBM's,
# walk_run and three_motions their CRBM's
experiments:
  walk:
    rbm: {epochs: 20}
    scenarios:
      walk_long: {seconds: 5}
      walk_held: {seconds: 2}
      perturbed: {runs: 8, seconds: 1}
      left_leg_shift: {seconds: 4}
  walk_root:
    rbm: {epochs: 20}
    scenarios:
      walk_long: {seconds: 5}
      walk_held: {seconds: 2}
      perturbed: {runs: 8, seconds: 1}
      left_leg_shift: {seconds: 4}
  walk_run:
    rbm: {epochs: 20}
    crbm: {epochs: 5}
    scenarios:
      walk_held: {schedule: [{hold: walk, seconds: 1}]}
      run_held: {schedule: [{hold: run, seconds: 1}]}
      walk_to_run: {schedule: [{hold: walk, seconds: 1}, {hold: run, seconds: 1.5}]}
      run_to_walk: {schedule: [{hold: run, seconds: 1}, {hold: walk, seconds: 1.5}]}
      ramp_up: {schedule: [{hold: walk, seconds: 0.5}, {ramp: run, seconds: 1}, {hold: run, seconds: 1}]}
      ramp_down: {schedule: [{hold: run, seconds: 0.5}, {ramp: walk, seconds: 1}, {hold: walk, seconds: 1}]}
      transitions_stochastic: {schedule: [{hold: walk, seconds: 1}, {hold: run, seconds: 1.5}]}
      bifurcation_sweep: {seconds: 1.5, sweep: {levels: {start: 0.0, stop: 1.0, num: 3}, starts: [walk, run]}}
  three_motions:
    crbm: {epochs: 5}
    scenarios:
      walk_held: {schedule: [{hold: walk, seconds: 1}]}
      run_held: {schedule: [{hold: run, seconds: 1}]}
      bend_complete: {schedule: [{hold: walk, seconds: 1}, {hold: bend, seconds: 1}, {hold: run, seconds: 1.5}]}
      bend_interrupted_mid: {schedule: [{hold: walk, seconds: 1}, {hold: bend, seconds: 0.5}, {hold: run, seconds: 1.5}]}
      bend_interrupted_early: {schedule: [{hold: walk, seconds: 1}, {hold: bend, seconds: 0.25}, {hold: run, seconds: 1.5}]}
      bend_hold: {schedule: [{hold: walk, seconds: 1}, {hold: bend, seconds: 1.5}]}
      bend_from_every_phase: {runs: 4, schedule: [{hold: walk, seconds: 1}, {hold: bend, seconds: 0.5}, {hold: run, seconds: 1}]}
