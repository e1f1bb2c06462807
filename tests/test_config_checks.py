"""Configs that are well-typed but cannot run.

Each is stopped at the DAG's start (``check_config``, from ``common.smk`` and every
stage command), or by the stage, with one line
``error: experiment <e>: <key> = <value>: <why and what to change>`` and no traceback.
The fuzz tests mutate every key of the shipped config (smoke settings merged in)
with a seeded generator (``tests/config_fuzz.py``).
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import config_fuzz
from tdbn.cli import main
from tdbn.experiments import stages
from tdbn.experiments.config import (
    MIN_TRAINING_WINDOWS,
    ConfigError,
    check_config,
    check_section,
    experiment_section,
    load_config,
)

REPO = Path(__file__).resolve().parents[1]
LINE = config_fuzz.CHECK_LINE


@pytest.fixture(scope="module")
def config() -> dict:
    return load_config(REPO / "config.yaml")


def _section(config, experiment, **changes):
    """The experiment's section with ``changes`` ({"crbm.order": 500, ...}) applied to it."""
    section = experiment_section(copy.deepcopy(config), experiment)
    for key, value in changes.items():
        *parents, last = key.split(".")
        target = section
        for part in parents:
            target = target[int(part)] if part.isdigit() else target[part]
        target[int(last) if last.isdigit() else last] = value
    return section


def _error(section, cmu_root=None) -> str:
    with pytest.raises(ConfigError) as info:
        check_section(section, cmu_root)
    message = str(info.value)
    assert LINE.match(message) and "\n" not in message, message
    return message


def test_shipped_config_passes(config, cmu_root):
    sections = check_config(config, cmu_root)
    assert list(sections) == list(config["experiments"])


def test_order_against_the_clip_lengths(config, cmu_root):
    message = _error(_section(config, "walk", **{"crbm.order": 500}), cmu_root)
    assert message.startswith("experiment walk: crbm.order = 500: clip walk has 115 frames at 40 fps")
    assert "crbm.order <= 114" in message
    # a clip with a stop is measured without its file
    message = _error(_section(config, "walk", **{"clips.0.stop": 10, "crbm.order": 4}))
    assert message.startswith("experiment walk: crbm.order = 4: clip walk has 4 frames")
    assert _error(_section(config, "walk", **{"clips.0.stop": 400}), cmu_root).startswith(
        "experiment walk: clips[0].stop = 400: subjects/02/02_01.amc has 343 frames")


@pytest.mark.parametrize("experiment, changes, start", [
    ("three_motions", {"clips.1.stop": 60}, "experiment three_motions: clips[1].stop = 60: not after start = 60"),
    ("walk", {"fps": 50}, "experiment walk: fps = 50: the model keeps every n-th frame"),
    ("walk", {"fps": 240}, "experiment walk: fps = 240:"),
    ("walk_run", {"scenarios.ramp_up.schedule.1.ramp": "jog"},
     'experiment walk_run: scenarios.ramp_up.schedule[1].ramp = "jog": not a clip of the experiment'),
    ("walk_run", {"scenarios.bifurcation_sweep.sweep.starts": ["walk", "jog"]},
     'experiment walk_run: scenarios.bifurcation_sweep.sweep.starts[1] = "jog"'),
    ("three_motions", {"scenarios.bend_hold.start": "swim"}, 'scenarios.bend_hold.start = "swim"'),
    ("walk_run", {"control.levels": {"walk": 0.0}}, "control.levels = {\"walk\": 0.0}: the gait scheme clamps "
     "a level per clip: add run"),
    ("three_motions", {"control.motions": ["walk", "run"]}, "control.motions = [\"walk\", \"run\"]: list every clip"),
    ("three_motions", {"crbm.hidden": 4}, "experiment three_motions: crbm.hidden = 4: one_hot splits the control "
     "units into 3 equal blocks: give a multiple of 3"),
    ("walk_run", {"crbm.hidden": 5}, None),  # gait: any number of units
    ("walk", {"control.levels": {"walk": 0.0}}, "control.levels = {\"walk\": 0.0}: used only by control scheme gait"),
    ("walk", {"scenarios.walk_long.seconds": 0.01}, "scenarios.walk_long.seconds = 0.01: less than one frame at 40 fps"),
    ("walk", {"scenarios.left_leg_shift.replay.from_frame": 400}, "scenarios.left_leg_shift.replay.from_frame = 400: "
     "the scenario has 400 frames"),
    ("walk", {"scenarios.perturbed.start_frame": 113}, "scenarios.perturbed.start_frame = 113: clip walk has 115 "
     "frames"),
    ("walk", {"seed": -1}, "experiment walk: seed = -1: seeds are integers >= 0"),
    ("walk", {"rbm.hidden_per_part": 1000}, "experiment walk: rbm.hidden_per_part = 1000: 5000 hidden units with "
     "crbm.order = 3 make the CRBM's autoregressive weights and their updates 1.8 GB"),
    ("walk", {"scenarios.perturbed.runs": 100000}, "scenarios.perturbed.runs = 100000: 100000 runs of 80 frames make"),
    ("walk_run", {"scenarios.walk_to_run.schedule": [{"hold": "run", "seconds": 2}]},
     "scenarios.walk_to_run.schedule = [{\"hold\": \"run\", \"seconds\": 2}]: its analysis reads a schedule"),
    # the bend analysis reads the motions asked for, so the bend's onset may be a ramp
    ("three_motions", {"scenarios.bend_complete.schedule": [
        {"hold": "walk", "seconds": 3}, {"ramp": "bend", "seconds": 0.5}, {"hold": "bend", "seconds": 2},
        {"hold": "run", "seconds": 4}]}, None),
    ("three_motions", {"scenarios.bend_complete.schedule": [
        {"hold": "walk", "seconds": 3}, {"hold": "run", "seconds": 4}]},
     "its analysis reads a schedule whose hold or ramp segments ask for walk, bend, run in turn"),
    ("walk_run", {"scenarios.transitions_stochastic.runs": 1}, "transitions_stochastic.runs = 1: its analysis "
     "compares runs"),
    ("walk", {"rbm.learning_rate": float("nan")}, "experiment walk: rbm.learning_rate = nan: not a finite number"),
])
def test_each_impossible_setting_names_its_key(config, cmu_root, experiment, changes, start):
    section = _section(config, experiment, **changes)
    if start is None:
        check_section(section, cmu_root)
        return
    assert start in _error(section, cmu_root)


def test_a_setting_missing_from_defaults_and_experiment(config):
    section = _section(config, "walk")
    del section["crbm"]["order"]
    assert _error(section) == ("experiment walk: crbm.order = null: not set: give it in defaults.crbm or "
                               "experiments.walk.crbm")


def test_snakemake_stops_at_the_start_with_one_line(cmu_root, tmp_path):
    """crbm.order 500 on the 115-frame walk stops Snakemake before anything trains."""
    (tmp_path / "order.yaml").write_text("experiments:\n  walk:\n    crbm: {order: 500}\n")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    env.pop("TDBN_CMU_ROOT", None)
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "-s", str(REPO / "Snakefile"), "-d", str(tmp_path),
         "--configfile", str(REPO / "config.yaml"), str(tmp_path / "order.yaml"), "--config",
         f"cmu_root={cmu_root}"],
        capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "error: experiment walk: crbm.order = 500: clip walk has 115 frames at 40 fps, and a CRBM window needs "
        "order + 1 frames of one clip: give crbm.order <= 114, or a longer clip"]
    assert not (tmp_path / "results").exists()


def test_stage_commands_run_the_same_checks(config, cmu_root, tmp_path, capsys):
    section = json.dumps(_section(config, "walk", **{"crbm.order": 500}))
    code = main(["preprocess", "--section", section, "--root", str(cmu_root), "--output", str(tmp_path / "d.h5")])
    assert code == 1
    err = capsys.readouterr().err
    assert err.startswith("error: experiment walk: crbm.order = 500:") and err.count("\n") == 1
    assert not list(tmp_path.iterdir())


def test_missing_clip_file_names_the_clip_key(config, cmu_root, tmp_path, capsys):
    section = json.dumps(_section(config, "walk", **{"clips.0.amc": "subjects/02/02_99.amc"}))
    assert main(["preprocess", "--section", section, "--root", str(cmu_root), "--output", str(tmp_path / "d.h5")]) == 1
    err = capsys.readouterr().err
    assert err.startswith('error: experiment walk: clips[0].amc = "subjects/02/02_99.amc": ') and "missing" in err
    assert err.count("\n") == 1


def _tiny(section, cmu_root, workdir: Path, crbm_lr=None):
    section["rbm"]["epochs"] = section["crbm"]["epochs"] = 2
    if crbm_lr is not None:
        section["crbm"]["learning_rate"] = crbm_lr
    workdir.mkdir(parents=True, exist_ok=True)
    stages.preprocess(section, cmu_root, workdir / "data.h5")
    stages.train_rbm(section, workdir / "data.h5", workdir / "rbm.h5")
    stages.encode(section, workdir / "data.h5", workdir / "rbm.h5", workdir / "hidden.h5")
    stages.train_crbm(section, workdir / "data.h5", workdir / "hidden.h5", workdir / "crbm.h5")


def test_few_training_windows_warn_in_the_log(config, cmu_root, tmp_path, capsys):
    """A 10-frame clip (4 frames at 40 fps, 1 window of order 3) trains, with a warning."""
    section = _section(config, "walk", **{"clips.0.stop": 10})
    check_section(section, cmu_root)
    _tiny(section, cmu_root, tmp_path)
    err = capsys.readouterr().err
    assert (f"warning: experiment walk: crbm.order = 3: the clips give 1 training windows, fewer than "
            f"{MIN_TRAINING_WINDOWS}") in err
    capsys.readouterr()
    _tiny(_section(config, "walk"), cmu_root, tmp_path / "full")
    assert "warning" not in capsys.readouterr().err  # 112 windows


def test_training_stages_train_in_the_configured_precision(config, cmu_root, tmp_path):
    """rbm.precision / crbm.precision reach the trainings: float64 artefacts either way,
    float32's a rounding away from float64's (the same draws), and keyed apart."""
    import h5py

    models = {}
    for precision in ("float64", "float32"):
        section = _section(config, "walk", **{"rbm.precision": precision, "crbm.precision": precision})
        _tiny(section, cmu_root, tmp_path / precision)
        for name in ("rbm", "crbm"):
            with h5py.File(tmp_path / precision / f"{name}.h5") as f:
                models[precision, name] = (np.asarray(f["weights"]), f.attrs["settings_sha256"])
    for name in ("rbm", "crbm"):
        (double, double_key), (single, single_key) = models["float64", name], models["float32", name]
        assert double.dtype == single.dtype == np.float64, name
        assert 0 < np.abs(double - single).max() < 1e-5, name
        assert double_key != single_key, name


def test_balanced_rows_give_every_clip_the_longest_clips_count():
    """A clip of 3 frames beside one of 5 is repeated from its start: 0 1 2 0 1."""
    clip_index = np.array([0, 0, 0, 0, 0, 1, 1, 1])
    assert stages.balanced_rows(clip_index).tolist() == [0, 1, 2, 3, 4, 5, 6, 7, 5, 6]
    assert stages.balanced_rows(np.zeros(4, dtype=int)).tolist() == [0, 1, 2, 3]


def test_balance_clips_trains_walk_run_on_as_many_run_frames_as_walk_frames(config, cmu_root, tmp_path, capsys):
    """rbm.balance_clips on the real walk and run: the log names the balanced count (twice the
    walk's frames) and the RBM differs from the one trained on every frame once."""
    import h5py

    weights = {}
    for balance in (False, True):
        section = _section(config, "walk_run", **{"rbm.balance_clips": balance})
        _tiny(section, cmu_root, tmp_path / str(balance))
        with h5py.File(tmp_path / str(balance) / "rbm.h5") as f:
            weights[balance] = f["weights"][()]
        with h5py.File(tmp_path / str(balance) / "data.h5") as f:
            counts = np.bincount(f["clip_index"][()])
    err = capsys.readouterr().err
    assert f"rbm.balance_clips: {2 * counts.max()} training frames" in err and counts.min() < counts.max()
    assert not np.array_equal(weights[False], weights[True])


def test_replay_without_any_period_names_its_delay(cmu_root, tmp_path):
    """A clip too short to hold a cycle: the replay's delay in cycles has no length (found by the fuzz)."""
    config = config_fuzz.smoke_config()
    config_fuzz.put(config, ("experiments", "walk_root", "clips", 0, "stop"), 10)
    outcome, message = config_fuzz.run_stages(config, "walk_root", cmu_root, tmp_path)
    assert outcome == "stage error", message
    assert LINE.match(message) and "\n" not in message
    assert message.startswith("experiment walk_root: scenarios.left_leg_shift.replay.delay_cycles = 0.5: ")
    assert message.endswith("give that clip a full cycle or more")
    assert not (tmp_path / "walk_root" / "generated" / "left_leg_shift.h5").exists()


def test_diverging_crbm_names_the_learning_rate(config, cmu_root, tmp_path):
    with pytest.raises(ConfigError) as info:
        _tiny(_section(config, "walk"), cmu_root, tmp_path, crbm_lr=1e300)
    message = str(info.value)
    assert LINE.match(message)
    assert message.startswith("experiment walk: crbm.learning_rate = 1e+300: CRBM diverged at epoch")
    assert message.endswith("lower crbm.learning_rate (e.g. to 1e+299)")
    assert not (tmp_path / "crbm.h5").exists()


# ----------------------------------------------------------------------------- the fuzz


def _assert_lines(report):
    tracebacks = [(r["key"], r["value"], r["message"] or r.get("stage_message")) for r in report["results"]
                  if "traceback" in (r["outcome"], r.get("stage_outcome"))]
    assert tracebacks == []
    for r in report["results"]:
        if r["outcome"] == "check":
            assert LINE.match(r["message"]) and "\n" not in r["message"], r
        if r["outcome"] == "schema":
            assert config_fuzz.SCHEMA_LINE.match(r["message"]) and "\n" not in r["message"], r
        if r.get("stage_outcome") == "stage error":
            assert LINE.match(r["stage_message"]) and "\n" not in r["stage_message"], r


def test_fuzz_every_key_at_the_dag_start(cmu_root):
    # every leaf once (461 with the baselines study's variants), then random ones up to 600
    report = config_fuzz.fuzz(cmu_root, count=600, seed=0)
    counts = config_fuzz.counts(report)
    print(counts)
    _assert_lines(report)
    keys = {r["key"] for r in report["results"]}
    assert len(keys) == len(config_fuzz.leaves(config_fuzz.smoke_config()))  # every key mutated
    assert counts["check"] >= 50 and counts["accepted"] >= 50 and counts["schema"] >= 50
    assert sum(counts.get(k, 0) for k in ("check", "accepted", "schema")) == len(report["results"]) >= 600


@pytest.mark.slow
def test_fuzz_accepted_mutations_run_through_the_stages(cmu_root):
    """A seeded sample of the mutations the checks accept, run in-process on 2 epochs: they run or fail in one line."""
    report = config_fuzz.fuzz(cmu_root, count=400, seed=1, stage_runs=30)
    counts = config_fuzz.counts(report)
    print(counts)
    _assert_lines(report)
    assert counts["stages: ran"] >= 15
