"""Scenario compilation: the control schedules the generator is driven by."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tdbn.experiments.config import experiment_section, load_config
from tdbn.experiments.scenarios import ScenarioError, compile_scenario, initial_past, onset_frames, scenario_seed
from tdbn.motion.dataset import segment_starts

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def config():
    return load_config(REPO / "config.yaml")


def test_walk_scenarios_have_the_contract_lengths(config):
    section = experiment_section(config, "walk")
    long_run = compile_scenario("walk_long", section["scenarios"]["walk_long"], section)
    assert (long_run.runs, long_run.n_frames) == (1, 60 * 40)
    perturbed = compile_scenario("perturbed", section["scenarios"]["perturbed"], section)
    assert (perturbed.runs, perturbed.n_frames) == (100, 80)
    assert perturbed.control.shape == (100, 80, 0)
    shift = compile_scenario("left_leg_shift", section["scenarios"]["left_leg_shift"], section)
    assert shift.n_frames == 400 and shift.spec["replay"]["from_frame"] == 100


def test_abrupt_switch_schedule(config):
    section = experiment_section(config, "walk_run")
    spec = section["scenarios"]["walk_to_run"]
    scenario = compile_scenario("walk_to_run", spec, section)
    assert scenario.n_frames == 400 and segment_starts(spec, 40) == [0, 120]
    np.testing.assert_array_equal(scenario.level[0, :120], 0.0)
    np.testing.assert_array_equal(scenario.level[0, 120:], 1.0)
    units = section["crbm"]["hidden"]
    assert scenario.control.shape == (1, 400, units)
    np.testing.assert_array_equal(scenario.control[0], np.repeat(scenario.level[0][:, None], units, axis=1))
    assert list(scenario.motion[0, [0, 119, 120, 399]]) == ["walk", "walk", "run", "run"]


def test_ramp_moves_linearly_between_steady_stretches(config):
    section = experiment_section(config, "walk_run")
    scenario = compile_scenario("ramp_down", section["scenarios"]["ramp_down"], section)
    level = scenario.level[0]
    np.testing.assert_array_equal(level[:80], 1.0)
    np.testing.assert_allclose(level[80:280], 1 - np.arange(1, 201) / 200)
    np.testing.assert_array_equal(level[280:], 0.0)
    assert np.all(np.diff(level[80:280]) < 0)


def test_control_onset_reaches_a_changed_control_linearly_and_is_cut_short(config):
    """generate.control_onset_seconds: each changed hold is approached over the onset from
    wherever the control was; a shorter segment leaves it part way; the request's label holds."""
    import copy

    section = copy.deepcopy(experiment_section(config, "three_motions"))
    section["generate"]["control_onset_seconds"] = 1.0  # 40 frames
    fps, walk, bend, run = 40, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0])
    spec = {"schedule": [{"hold": "walk", "seconds": 1}, {"hold": "bend", "seconds": 0.25},
                         {"hold": "run", "seconds": 2}]}
    control = compile_scenario("interrupted", spec, section).control[0]
    np.testing.assert_array_equal(control[:fps], np.tile(walk, (fps, 1)))  # unchanged: exactly held
    w = (np.arange(1, 11) / 40)[:, None]
    np.testing.assert_allclose(control[fps : fps + 10], (1 - w) * walk + w * bend)  # cut at 10/40
    reached = control[fps + 9]
    w = (np.arange(1, 81) / 40).clip(max=1)[:, None]
    np.testing.assert_allclose(control[fps + 10 :], (1 - w) * reached + w * run)
    np.testing.assert_array_equal(control[-40:], np.tile(run, (40, 1)))
    motion = compile_scenario("interrupted", spec, section).motion[0]
    assert list(motion[[fps - 1, fps, fps + 10]]) == ["walk", "bend", "run"]
    # no onset (absent or 0): a step, as the thesis switches
    section["generate"]["control_onset_seconds"] = 0
    np.testing.assert_array_equal(compile_scenario("interrupted", spec, section).control[0, fps], bend)


def test_sweep_runs_every_level_from_every_start(config):
    section = experiment_section(config, "walk_run")
    scenario = compile_scenario("bifurcation_sweep", section["scenarios"]["bifurcation_sweep"], section)
    assert scenario.runs == 42 and scenario.start_clips[:4] == ["walk", "run", "walk", "run"]
    np.testing.assert_allclose(scenario.level[::2, 0], np.linspace(0, 1, 21))
    assert np.all(scenario.level == scenario.level[:, :1])


def test_one_hot_schedule_of_the_bend(config):
    section = experiment_section(config, "three_motions")
    section["generate"]["control_onset_seconds"] = 0.0  # the thesis's step (the onset: the test above)
    spec = {"start": "walk", "schedule": [{"hold": "walk", "seconds": 3}, {"hold": "bend", "seconds": 0.9},
                                          {"hold": "run", "seconds": 4}]}
    scenario = compile_scenario("bend_interrupted_mid", spec, section)
    assert segment_starts(spec, 40) == [0, 120, 156]
    units = section["crbm"]["hidden"]
    block = {name: np.repeat(np.eye(3)[i], units // 3) for i, name in enumerate(["walk", "bend", "run"])}
    np.testing.assert_array_equal(scenario.control[0, 0], block["walk"])
    np.testing.assert_array_equal(scenario.control[0, 119], block["walk"])
    np.testing.assert_array_equal(scenario.control[0, 120], block["bend"])
    np.testing.assert_array_equal(scenario.control[0, 156], block["run"])
    assert np.isnan(scenario.level).all()


def test_bad_scenarios_are_clear_errors(config):
    section = experiment_section(config, "walk_run")
    with pytest.raises(ScenarioError, match="segment 0.*bend"):
        compile_scenario("x", {"schedule": [{"hold": "bend", "seconds": 1}]}, section)
    with pytest.raises(ScenarioError, match="start clip 'jog'"):
        compile_scenario("x", {"start": "jog", "seconds": 1}, section)
    walk = experiment_section(config, "walk")
    with pytest.raises(ScenarioError, match="no control"):
        compile_scenario("x", {"schedule": [{"hold": "walk", "seconds": 1}]}, walk)


def test_initial_past_is_the_start_clip_newest_first_and_noise_is_seeded(config):
    section = experiment_section(config, "walk_run")
    scenario = compile_scenario("run_to_walk", section["scenarios"]["run_to_walk"], section)
    hidden = np.random.default_rng(0).random((173, 150))
    clip_index = np.r_[np.zeros(115, int), np.ones(58, int)]
    past = initial_past(hidden, clip_index, ["walk", "run"], scenario, 3, np.random.default_rng(1))
    np.testing.assert_array_equal(past[0], hidden[[117, 116, 115]])
    noisy = compile_scenario("p", {"runs": 5, "seconds": 1, "initial_noise": 2.0, "start": "walk"}, section)
    a = initial_past(hidden, clip_index, ["walk", "run"], noisy, 3, np.random.default_rng(scenario_seed(0, "p")))
    b = initial_past(hidden, clip_index, ["walk", "run"], noisy, 3, np.random.default_rng(scenario_seed(0, "p")))
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0 and a.max() <= 1 and not np.allclose(a[0], a[1])


def test_bend_from_every_phase_steps_the_switch_through_one_cycle(config):
    section = experiment_section(config, "three_motions")
    spec = section["scenarios"]["bend_from_every_phase"]
    period = 44.6
    scenario = compile_scenario("bend_from_every_phase", spec, section, period_frames=period)
    assert scenario.runs == 48
    switches = np.array([np.flatnonzero(m == "bend")[0] for m in scenario.motion])
    runs = np.array([np.flatnonzero(m == "run")[0] for m in scenario.motion])
    np.testing.assert_array_equal(switches - switches[0], np.round(period * np.arange(48) / 48))
    assert switches[0] == 120 and switches[-1] - switches[0] < period
    np.testing.assert_array_equal(runs - switches, 100)  # bend held 2.5 s in every run
    assert np.all(scenario.n_frames - runs >= 120)  # then at least 3 s of running
    # each run's own control: the bend unit reached over the 0.5 s onset after its switch, held to its run
    bend_unit = section["control"]["motions"].index("bend")
    onset = onset_frames(section)
    assert onset == 20
    for number in (0, 47):
        bend, switch, run = scenario.control[number, :, bend_unit], switches[number], runs[number]
        np.testing.assert_array_equal(bend[:switch], 0)
        np.testing.assert_allclose(bend[switch : switch + onset], np.arange(1, onset + 1) / onset)
        np.testing.assert_array_equal(bend[switch + onset - 1 : run], 1)
        assert bend[run] < 1
    with pytest.raises(ScenarioError, match="phase_steps needs the period"):
        compile_scenario("bend_from_every_phase", spec, section)
