"""The fidelity measures (tdbn.measures.fidelity) on cases whose answer is known."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tdbn.measures import fidelity as F

FPS = 40.0
UNIT_M = F.metres_per_unit(0.45)  # CMU's skeletons: one unit is 1/0.45 inch


def _gait(n_frames: int, period: float, shift: float = 0.0, channels: int = 3) -> np.ndarray:
    """(T, D) a periodic multi-channel signal with harmonics, each channel its own shape."""
    t = np.arange(n_frames)[:, None] + shift
    d = np.arange(1, channels + 1)[None, :]
    w = 2 * np.pi * t / period
    return 10 * np.sin(w + d) + 3 * d * np.cos(2 * w) + 1.5 * np.sin(3 * w - d)


# ------------------------------------------------------------------ windows


def test_windows_are_consecutive_and_the_steady_half_is_the_second():
    x = np.arange(23.0)[:, None]
    np.testing.assert_array_equal(F.windows(x, 5)[:, :, 0], np.arange(20.0).reshape(4, 5))
    np.testing.assert_array_equal(F.steady_half(np.arange(7)), [3, 4, 5, 6])
    with pytest.raises(ValueError, match="no window of 30 frames"):
        F.windows(x, 30)


# ------------------------------------------------------------------ NPSS


def test_npss_of_a_time_shifted_periodic_copy_is_zero():
    reference = _gait(100, 25.0)  # four whole periods: a shift is a circular shift
    shifted = _gait(300, 25.0, shift=7.3)
    assert F.npss(reference, F.windows(shifted, 100)) == pytest.approx(0.0, abs=1e-9)
    # nor does a mean offset count (each window's mean is taken out): the spectrum of the motion about it
    assert F.npss(reference, F.windows(shifted + [0.5, -2.0, 1.0], 100)) == pytest.approx(0.0, abs=1e-9)
    # LaFAN1's fast_npss squares the real part alone, which a time shift changes
    real = np.real(np.fft.fft(reference, axis=0)) ** 2
    real_shifted = np.real(np.fft.fft(shifted[:100], axis=0)) ** 2
    assert not np.allclose(real, real_shifted)


def test_npss_of_another_frequency_is_far_and_grows_with_it():
    reference = _gait(100, 25.0)
    near, far = F.npss(reference, _gait(100, 20.0)), F.npss(reference, _gait(100, 10.0))
    assert 0.1 < near < far
    # a generated channel that does not move at all is as far as a spectrum can be
    assert F.npss(reference, np.zeros((100, 3))) > far


def test_npss_leaves_out_channels_the_reference_never_moves():
    reference = np.hstack([_gait(100, 25.0, channels=1), np.zeros((100, 1))])
    generated = np.hstack([_gait(100, 25.0, shift=3, channels=1), np.random.default_rng(0).normal(size=(100, 1))])
    assert F.npss(reference, generated) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="no power"):
        F.npss(np.zeros((100, 2)), generated)


# ------------------------------------------------------------------ power spectra


def test_power_spectrum_kl_of_a_shifted_copy_is_zero_both_ways():
    training = F.power_spectrum(_gait(100, 25.0))
    generated = F.power_spectrum(F.windows(_gait(400, 25.0, shift=11.0), 100))
    assert F.power_spectrum_kl(generated, training) == pytest.approx(0.0, abs=1e-9)
    assert F.power_spectrum_kl(training, generated) == pytest.approx(0.0, abs=1e-9)
    offset = F.power_spectrum(F.windows(_gait(400, 25.0, shift=11.0) + 0.5, 100))
    assert F.power_spectrum_kl(offset, training) == pytest.approx(0.0, abs=1e-9)


def test_power_spectrum_entropy_of_a_sinusoid_is_log_two():
    # over whole periods a sinusoid's power sits in two bins, +f and -f: entropy log 2
    x = np.sin(2 * np.pi * np.arange(100) / 25.0)[:, None]
    spectrum = F.power_spectrum(x)
    np.testing.assert_allclose(spectrum.sum(axis=0), 1.0)
    assert F.power_spectrum_entropy(spectrum) == pytest.approx(np.log(2), abs=1e-6)


def test_power_spectrum_kl_of_noise_against_a_gait_is_large_and_not_symmetric():
    training = F.power_spectrum(_gait(100, 25.0))
    noise = F.power_spectrum(np.random.default_rng(1).normal(size=(4, 100, 3)))
    forward, backward = F.power_spectrum_kl(noise, training), F.power_spectrum_kl(training, noise)
    assert forward > 1.0 and backward > 1.0
    assert abs(forward - backward) > 0.1
    assert F.power_spectrum_entropy(noise) > F.power_spectrum_entropy(training) + 1.0


# ------------------------------------------------------------------ periodic amplitude


def test_periodic_amplitude_of_a_sinusoid_on_a_trend_is_its_rms():
    t = np.arange(230.0)
    x = 5.0 + 0.05 * t + 8.0 * np.sin(2 * np.pi * t / 23.0 + 0.4)
    assert F.periodic_amplitude(x, 23.0)[0] == pytest.approx(8.0 / np.sqrt(2), rel=1e-9)
    with pytest.raises(ValueError, match="needs a period"):
        F.periodic_amplitude(x, float("nan"))


def test_periodic_amplitude_ratio_of_a_scaled_copy_is_the_scale_at_either_period():
    training = _gait(115, 44.0)
    generated = 0.7 * _gait(400, 41.5, shift=5.0)  # its own (faster) period, 0.7 of the swing
    result = F.periodic_amplitude_ratio(training, 44.0, generated, 41.5)
    np.testing.assert_allclose(result.ratio, 0.7, rtol=1e-9)
    assert result.summary() == pytest.approx({"min": 0.7, "median": 0.7, "max": 0.7, "channels": 3})
    same = F.periodic_amplitude_ratio(training, 44.0, _gait(400, 41.5, shift=5.0), 41.5)
    np.testing.assert_allclose(same.ratio, 1.0, rtol=1e-9)


def test_periodic_amplitude_ratio_fails_a_wrong_period_and_leaves_out_small_swings():
    training = _gait(115, 44.0)
    # measured at the training's period, a generated gait of another period loses its harmonics
    off = F.periodic_amplitude_ratio(training, 44.0, _gait(400, 30.0), 44.0)
    assert np.all(off.ratio < 0.5)
    # a channel that swings under 2 degrees (periodic std) does not count
    t = np.arange(115.0)
    small = np.column_stack([training[:, 0], 1.5 * np.sqrt(2) * np.sin(2 * np.pi * t / 44.0)])
    result = F.periodic_amplitude_ratio(small, 44.0, 3 * small, 44.0)
    np.testing.assert_array_equal(result.included, [True, False])
    assert np.isnan(result.ratio[1]) and result.summary()["channels"] == 1


# ------------------------------------------------------------------ feet


def _tracks(left_xz_speed, right_xz_speed, left_height=0.0, right_height=0.0, root_speed=30.0, n_frames=80):
    """Feet of one joint each on flat ground, the body walking +z (heading 0) at root_speed units/s;
    each foot moves at a constant (x, z) velocity at a constant height."""
    t = np.arange(n_frames)[:, None] / FPS
    feet = np.zeros((n_frames, 2, 1, 3))
    for foot, (speed, height) in enumerate(((left_xz_speed, left_height), (right_xz_speed, right_height))):
        feet[:, foot, 0, 0] = speed[0] * t[:, 0]
        feet[:, foot, 0, 2] = speed[1] * t[:, 0]
        feet[:, foot, 0, 1] = height
    root = np.zeros((n_frames, 3))
    root[:, 1] = 17.0
    root[:, 2] = root_speed * t[:, 0]
    # one more joint per foot, higher: the lowest joint is the one measured
    feet = np.concatenate([feet, feet + [0.0, 3.0, 0.0]], axis=2)
    return F.FootTracks(feet, root, np.zeros(n_frames))


def test_a_sliding_foot_in_contact_is_skating_at_its_speed():
    slide = 12.0  # units/s, above guided-motion-diffusion's 0.5 m/s (8.86 units/s)
    tracks = _tracks((0.0, 0.0), (0.0, slide))
    contact, speed = F.foot_contact(tracks, FPS, UNIT_M)
    assert contact.all()
    np.testing.assert_allclose(speed[:, 1], slide)
    np.testing.assert_allclose(F.foot_slide_speeds(tracks, FPS, UNIT_M), [0.0, slide])
    # the averaging window (zero outside the motion) drops the ends' few frames
    share = F.foot_skating_share(tracks, FPS, UNIT_M)
    assert 0.85 < share < 1.0
    # a lateral slide is a slide too
    assert F.foot_slide_speeds(_tracks((9.0, 0.0), (0.0, 0.0)), FPS, UNIT_M)[0] == pytest.approx(9.0)


def test_a_planted_or_slow_foot_does_not_skate():
    assert F.foot_skating_share(_tracks((0.0, 0.0), (0.0, 0.0)), FPS, UNIT_M) == 0.0
    slow = _tracks((0.0, 0.0), (0.0, 6.0))  # under 0.5 m/s: creeping, not skating
    assert F.foot_skating_share(slow, FPS, UNIT_M) == 0.0
    np.testing.assert_allclose(F.foot_slide_speeds(slow, FPS, UNIT_M), [0.0, 6.0])


def test_a_swinging_or_lifted_foot_is_not_in_contact():
    # the right foot overtakes the body (60 units/s against 30) near the ground: a swing
    swing = _tracks((0.0, 0.0), (0.0, 60.0))
    contact, _ = F.foot_contact(swing, FPS, UNIT_M)
    assert contact[:, 0].all() and not contact[:, 1].any()
    assert F.foot_skating_share(swing, FPS, UNIT_M) == 0.0
    # 6 cm above its ground: lifted (the other foot's ground is its own)
    lifted = _tracks((0.0, 0.0), (0.0, 12.0), right_height=0.06 / UNIT_M)
    lifted.feet[:40, 1, :, 1] -= 0.06 / UNIT_M  # the foot stood on the ground for the first second
    contact, _ = F.foot_contact(lifted, FPS, UNIT_M)
    assert contact[:38, 1].all() and not contact[40:, 1].any()
    # a treadmill stride: the body stands still and the planted foot slides back under it
    treadmill = _tracks((0.0, -20.0), (0.0, 0.0), root_speed=0.0)
    assert F.foot_slide_speeds(treadmill, FPS, UNIT_M)[0] == pytest.approx(20.0)
    assert F.foot_skating_share(treadmill, FPS, UNIT_M) > 0.85


def test_metres_per_unit_of_cmu():
    assert F.metres_per_unit(0.45) == pytest.approx(0.056444, rel=1e-4)
    assert F.CONTACT_HEIGHT_M / UNIT_M == pytest.approx(0.886, rel=1e-3)


def test_feet_of_the_training_walk_are_planted_and_of_its_treadmill_slide(cmu_root, skeleton):
    """The real walk 02_01 placed by its own root: few skating steps, a slow planted foot;
    the same angles on a held root (a treadmill): every planted foot slides at the pace."""
    from tdbn.motion.acclaim import read_amc
    from tdbn.motion.root import ROOT_CHANNELS, ground_contact, path_length, root_velocity

    motion = read_amc(cmu_root / "subjects" / "02" / "02_01.amc", skeleton)
    channels = skeleton.channels()
    angles, root = motion.angles(channels)[::3], motion.root[::3]
    walk = F.foot_tracks(skeleton, [*channels, *ROOT_CHANNELS], np.hstack([angles, root_velocity(skeleton, root)]))
    pace = path_length(skeleton, root) / ((len(root) - 1) / FPS)
    contact, _ = F.foot_contact(walk, FPS, UNIT_M)
    assert np.all((contact.mean(axis=0) > 0.4) & (contact.mean(axis=0) < 0.8))  # stance: about 60% of a stride
    assert F.foot_skating_share(walk, FPS, UNIT_M) < 0.1
    assert np.all(F.foot_slide_speeds(walk, FPS, UNIT_M) < 0.2 * pace)
    held = ground_contact(skeleton, channels, angles)
    treadmill = F.foot_tracks(skeleton, [*channels, *ROOT_CHANNELS], np.hstack([angles, root_velocity(skeleton, held)]))
    assert np.all(F.foot_slide_speeds(treadmill, FPS, UNIT_M) > 0.6 * pace)
    assert F.foot_skating_share(treadmill, FPS, UNIT_M) > 0.5
    with pytest.raises(ValueError, match="root channels"):
        F.foot_tracks(skeleton, channels, angles)


def test_noise_on_the_leg_angles_alone_makes_planted_feet_slide(cmu_root, skeleton):
    """The yardstick of foot-noise: per-frame noise of 0.1 degrees on the legs already slides the
    training walk's planted feet faster; none leaves them as they are, bit for bit."""
    from tdbn.motion.acclaim import read_amc
    from tdbn.motion.root import ROOT_CHANNELS, root_velocity

    motion = read_amc(cmu_root / "subjects" / "02" / "02_01.amc", skeleton)
    joint_channels = skeleton.channels()
    channels = [*joint_channels, *ROOT_CHANNELS]
    angles = np.hstack([motion.angles(joint_channels)[::3], root_velocity(skeleton, motion.root[::3])])
    legs = [k for k, name in enumerate(joint_channels) if name.split(".")[0] in
            ("lfemur", "ltibia", "lfoot", "ltoes", "rfemur", "rtibia", "rfoot", "rtoes")]
    clean = F.foot_slide_under_noise(skeleton, channels, angles, legs, 0.0, FPS, UNIT_M, np.random.default_rng(0))
    assert clean == (1.0, F.foot_skating_share(F.foot_tracks(skeleton, channels, angles), FPS, UNIT_M))
    ratios = [F.foot_slide_under_noise(skeleton, channels, angles, legs, std, FPS, UNIT_M,
                                       np.random.default_rng(0))[0] for std in (0.1, 0.5)]
    assert 1.1 < ratios[0] < ratios[1]
    assert F.foot_slide_under_noise(skeleton, channels, angles, [], 0.5, FPS, UNIT_M,
                                    np.random.default_rng(0))[0] == 1.0


def test_foot_noise_prints_the_yardstick_of_a_root_cell_and_refuses_one_without_root(smoke_dag, capsys):
    from tdbn.cli import main

    results = smoke_dag / "results"
    assert main(["foot-noise", str(results / "walk_root"), "--std", "0", "0.2", "--draws", "2"]) == 0
    header, *rows = capsys.readouterr().out.strip().splitlines()
    assert header.split() == ["std_degrees", "foot_slide_speed_ratio", "foot_skating_share"]
    (std0, ratio0, _), (std1, ratio1, _) = [tuple(map(float, row.split())) for row in rows]
    assert (std0, ratio0, std1) == (0.0, 1.0, 0.2) and ratio1 > 1.0
    assert main(["foot-noise", str(results / "walk")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no root channels" in err[0] and "results/walk_root" in err[0]


# ------------------------------------------------------------------ the bottom RBM


def test_rbm_roundtrip_of_an_rbm_without_weights_is_its_visible_bias():
    from tdbn.models.trained import TrainedRBM

    bias = np.array([0.5, -1.0, 2.0])
    rbm = TrainedRBM(np.zeros((3, 4)), bias, np.zeros(4))
    frames = np.random.default_rng(2).normal(size=(10, 3))
    np.testing.assert_allclose(F.rbm_roundtrip(rbm, frames), np.tile(bias, (10, 1)))
    # with weights the frames come back changed, not as the bias
    rbm = TrainedRBM(np.random.default_rng(3).normal(size=(3, 4)), bias, np.zeros(4))
    assert not np.allclose(F.rbm_roundtrip(rbm, frames), bias)


# ------------------------------------------------------------------ the fidelity group of metrics/summary.csv


@pytest.fixture(scope="module")
def walk_root_dataset(cmu_root):
    from pathlib import Path

    from tdbn.experiments.config import experiment_section, load_config
    from tdbn.motion import dataset

    section = experiment_section(load_config(Path(__file__).resolve().parents[1] / "config.yaml"), "walk_root")
    return dataset.build_dataset(cmu_root, section["clips"], section["control"], 20, 40, root_motion=section["root"])


def _held_walk(data, angles_td, skeleton, scenario="walk_held"):
    from tdbn.artifacts import Artifact
    from tdbn.measures.metrics import Experiment

    datasets = {**data.datasets(), "channels": np.array(data.channels), "clip_names": np.array(data.clip_names)}
    spec = '{"name": "%s", "start": "walk", "schedule": [{"hold": "walk", "seconds": 10}]}' % scenario
    generated = {scenario: Artifact(path=f"{scenario}.h5", datasets={"angles": angles_td[None],
                                                                     "start_clip": np.array(["walk"])},
                                    attrs={"scenario": spec, "mode": "mean_field"})}
    return Experiment(Artifact(path="data.h5", datasets=datasets, attrs={"fps": 40.0}), generated, skeleton)


def test_the_training_walk_held_meets_every_fidelity_target_and_its_treadmill_misses_the_feet(
        walk_root_dataset, skeleton):
    from tdbn.measures.catalogue import FIDELITY_GROUP
    from tdbn.measures.metrics import fidelity_metrics

    data = walk_root_dataset
    # a "generated" walk whose steady second half is the training clip itself
    tables = fidelity_metrics(_held_walk(data, np.vstack([data.angles, data.angles]), skeleton))
    rows = tables["summary"].set_index("metric")
    assert set(rows["group"]) == {FIDELITY_GROUP}
    assert rows.loc["npss_walk_held", "value"] == pytest.approx(0.0, abs=1e-9)
    assert rows.loc["power_spectrum_kl_walk_held", "value"] == pytest.approx(0.0, abs=1e-9)
    assert rows.loc["power_spectrum_kl_reverse_walk_held", "value"] == pytest.approx(0.0, abs=1e-9)
    for stat in ("min", "median", "max"):
        assert rows.loc[f"periodic_amplitude_ratio_{stat}_walk_held", "value"] == pytest.approx(1.0)
    assert rows.loc["periodic_amplitude_channels_walk_held", "value"] >= 20
    assert rows.loc["foot_skating_share_walk_held", "value"] == rows.loc["foot_skating_share_training", "value"]
    assert rows.loc["foot_slide_speed_ratio_walk_held", "value"] == pytest.approx(1.0)
    targeted = rows[rows["target"] != ""]
    assert len(targeted) == 4 and targeted["ok"].astype(bool).all()
    amplitude = tables["periodic_amplitude"]
    assert set(amplitude["scenario"]) == {"walk_held"} and len(amplitude) == 56
    # the same legs on a treadmill: the planted feet slide at the pace
    treadmill = data.angles.copy()
    treadmill[:, [data.channels.index(c) for c in ("root.forward", "root.lateral", "root.turn")]] = 0.0
    rows = fidelity_metrics(_held_walk(data, np.vstack([treadmill, treadmill]), skeleton))["summary"]
    rows = rows.set_index("metric")
    assert rows.loc["foot_slide_speed_ratio_walk_held", "value"] > 3.0
    assert not bool(rows.loc["foot_slide_speed_ratio_walk_held", "ok"])
    assert not bool(rows.loc["foot_skating_share_walk_held", "ok"])
    # the angles alone are as in training
    assert rows.loc["periodic_amplitude_ratio_min_walk_held", "value"] == pytest.approx(1.0)


def test_a_walk_that_stops_misses_the_periodic_ratio_and_a_switch_is_not_held(walk_root_dataset, skeleton):
    from tdbn.measures.metrics import fidelity_metrics, held_gait

    data = walk_root_dataset
    still = np.vstack([data.angles, np.tile(data.angles[:1], (len(data.angles), 1))])
    rows = fidelity_metrics(_held_walk(data, still, skeleton))["summary"].set_index("metric")
    assert np.isnan(rows.loc["periodic_amplitude_ratio_min_walk_held", "value"])
    assert rows.loc["periodic_amplitude_ratio_min_walk_held", "ok"] is False
    # a held half shorter than the training clip holds no window for the spectra: NaN, no target
    short = fidelity_metrics(_held_walk(data, data.angles[:150], skeleton))["summary"].set_index("metric")
    assert np.isnan(short.loc["npss_walk_held", "value"]) and short.loc["npss_walk_held", "target"] == ""
    assert np.isfinite(short.loc["foot_slide_speed_ratio_walk_held", "value"])
    exp = _held_walk(data, still, skeleton, scenario="walk_long")
    assert held_gait(exp, "walk_long") == "walk"
    # as the generate stage writes it: every setting, the defaults too; noise on the start is not held
    written = {"name": "walk_long", "runs": 1, "seconds": 10, "start": "walk", "start_frame": 0}
    exp.generated["walk_long"].attrs["scenario"] = json.dumps({**written, "initial_noise": 0.0})
    assert held_gait(exp, "walk_long") == "walk"
    exp.generated["walk_long"].attrs["scenario"] = json.dumps({**written, "initial_noise": 1.0})
    assert held_gait(exp, "walk_long") is None
    exp.generated["walk_long"].attrs["scenario"] = (
        '{"start": "walk", "schedule": [{"hold": "walk", "seconds": 3}, {"hold": "run", "seconds": 7}]}')
    assert held_gait(exp, "walk_long") is None


def test_the_amplitude_figure_draws_every_held_scenario_and_names_a_missing_table(tmp_path, capsys):
    import pandas as pd

    from tdbn.cli import main

    rows = []
    for scenario, gait, scale in (("walk_held", "walk", 1.0), ("run_held", "run", 0.5)):
        for k, amplitude in enumerate([0.5, 1.5, 3.0, 8.0, 20.0]):
            generated = scale * amplitude * (1.4 if k == 4 else 1.0)
            rows.append({"scenario": scenario, "gait": gait, "channel": f"joint{k}.rx",
                         "training_degrees": amplitude, "generated_degrees": generated,
                         "ratio": generated / amplitude if amplitude >= 2 else np.nan, "included": amplitude >= 2})
    metrics = tmp_path / "metrics"
    metrics.mkdir()
    pd.DataFrame(rows).to_csv(metrics / "periodic_amplitude.csv", index=False)
    output = tmp_path / "periodic_amplitude.png"
    assert main(["amplitude-figure", "--metrics", str(metrics), "--output", str(output)]) == 0
    assert output.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and output.stat().st_size > 20_000
    with pytest.raises(SystemExit, match="no periodic amplitude table"):
        main(["amplitude-figure", "--metrics", str(tmp_path), "--output", str(tmp_path / "none.png")])
    assert not (tmp_path / "none.png").exists()


def test_the_slide_speed_ratio_is_the_worse_foot_over_its_own_reference():
    assert F.foot_slide_speed_ratio(np.array([1.0, 3.0]), np.array([0.5, 2.0])) == 2.0
    assert F.foot_slide_speed_ratio(np.array([1.0, 1.5]), np.array([1.0, 1.0])) == 1.5
