"""Tests of tdbn.measures.analysis on constructed signals whose answers are known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tdbn.measures import analysis as an

FPS = 40.0


def sine_channels(n_frames: int, period_frames: float, n_channels: int = 6, phase0: float = 0.0):
    """(T, D) sines of one period with channel phases spread over a cycle and a 2nd
    harmonic, so the signal is periodic but not sinusoidal."""
    t = np.arange(n_frames)[:, None]
    phases = phase0 + 2 * np.pi * np.arange(n_channels)[None, :] / n_channels
    w = 2 * np.pi / period_frames
    return np.sin(w * t + phases) + 0.3 * np.cos(2 * w * t + 2 * phases)


def orthogonal_cycle(period: int, n_channels: int = 8) -> np.ndarray:
    """(P, D) cycle living in channels 0 and 1 only (a circle of radius 1)."""
    t = np.arange(period)
    cycle = np.zeros((period, n_channels))
    cycle[:, 0] = np.cos(2 * np.pi * t / period)
    cycle[:, 1] = np.sin(2 * np.pi * t / period)
    return cycle


# ----------------------------------------------------------------------------
def test_rms_distance_known_values_and_broadcasting():
    a = np.zeros(4)
    b = np.array([1.0, -1.0, 1.0, -1.0])
    assert an.rms_distance(a, b) == pytest.approx(1.0)
    assert an.rms_distance(a, np.array([2.0, 0, 0, 0])) == pytest.approx(1.0)  # sqrt(4/4)
    # independent of D for a uniform offset
    assert an.rms_distance(np.zeros(56), np.full(56, 0.5)) == pytest.approx(0.5)
    d = an.rms_distance(np.zeros((3, 1, 4)), np.arange(2)[None, :, None] * np.ones((1, 2, 4)))
    assert d.shape == (3, 2)
    np.testing.assert_allclose(d, [[0, 1]] * 3)


def test_nearest_frames_matches_brute_force_and_chunks():
    rng = np.random.default_rng(0)
    reference = rng.normal(size=(50, 7))
    perm = rng.permutation(50)
    frames = reference[perm] + 1e-3 * rng.normal(size=(50, 7))
    index, distance = an.nearest_frames(frames, reference, max_block_elements=7 * 50 * 3)
    np.testing.assert_array_equal(index, perm)
    brute = np.sqrt(((frames[:, None] - reference[None]) ** 2).mean(-1))
    np.testing.assert_allclose(distance, brute.min(1))
    # tiny budget: one frame per chunk, same answer
    index1, distance1 = an.nearest_frames(frames, reference, max_block_elements=1)
    np.testing.assert_array_equal(index1, index)
    np.testing.assert_allclose(distance1, distance)
    with pytest.raises(ValueError):
        an.nearest_frames(frames, reference[:, :3])


def test_label_frames_by_nearest_training_clip():
    walk = np.zeros((10, 3)) + np.linspace(0, 1, 10)[:, None]
    run = walk + 5.0
    training = np.vstack([walk, run])
    clip_index = np.repeat([0, 1], 10)
    frames = np.array([[0.2, 0.2, 0.2], [5.9, 6.0, 6.1], [2.0, 2.0, 2.0], [3.1, 3.1, 3.1]])
    labels = an.label_frames(frames, training, clip_index, ["walk", "run"])
    assert labels.tolist() == ["walk", "run", "walk", "run"]
    assert an.label_frames(frames, training, clip_index).tolist() == [0, 1, 0, 1]
    # leading axes are kept
    assert an.label_frames(np.stack([frames, frames]), training, clip_index).shape == (2, 4)


def test_majority_fraction_frames_in():
    labels = np.array(["walk"] * 9 + ["run"] * 1 + ["run"] * 30)
    assert an.majority_label(labels) == "run"
    assert an.majority_label(labels[:10]) == "walk"
    assert an.fraction_labelled(labels, "walk", slice(0, 10)) == pytest.approx(0.9)
    assert an.fraction_labelled(labels, "run", slice(-20, None)) == 1.0
    assert an.fraction_labelled(labels, "bend") == 0.0
    assert np.isnan(an.fraction_labelled(labels, "walk", slice(5, 5)))
    assert an.frames_in(labels, "run") == 31
    assert an.frames_in(labels, "bend") == 0


def test_first_stable_to_end_and_stretch():
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 1], dtype=bool)
    assert an.first_stable(mask) == 4
    assert an.first_stable(mask, start=6) == 6
    assert an.first_stable(mask, stay_frames=2) == 1
    assert an.first_stable(mask, stay_frames=3) == 4
    assert an.first_stable(mask, stay_frames=5) == -1
    assert an.first_stable(np.array([1, 1, 0], dtype=bool)) == -1
    assert an.first_stable(np.ones(5, dtype=bool)) == 0
    assert an.first_stable(mask, start=20) == -1


def test_first_stable_for_a_fraction_of_the_rest():
    # one stray False in the last ten frames: 90% of the rest still holds from frame 2
    mask = np.array([0, 0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1], dtype=bool)
    assert an.first_stable(mask) == 7
    assert an.first_stable(mask, fraction=0.9) == 2
    assert an.first_stable(mask, fraction=0.95) == 7
    assert an.first_stable(np.zeros(5, dtype=bool), fraction=0.5) == -1
    # the frame it starts from must itself hold
    assert an.first_stable(np.array([0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1], dtype=bool), fraction=0.9) == 1


def test_max_channel_step_sees_one_joint_jump():
    x = np.zeros((5, 10))
    x[3:, 7] = 0.8  # one channel jumps; the RMS over all ten is only 0.25
    assert an.max_channel_step(x) == pytest.approx(0.8)
    assert an.max_step(x) == pytest.approx(0.8 / np.sqrt(10))


# ----------------------------------------------------------------------------
def test_distance_to_cycle_on_and_off_cycle():
    cycle = orthogonal_cycle(40)
    on = np.roll(cycle, 7, axis=0)
    np.testing.assert_allclose(an.distance_to_cycle(on, cycle), 0.0, atol=1e-12)
    off = on.copy()
    off[:, 5] = 0.8  # orthogonal offset in one of 8 channels: rms = 0.8 / sqrt(8)
    np.testing.assert_allclose(an.distance_to_cycle(off, cycle), 0.8 / np.sqrt(8))
    runs = np.stack([on, off])
    assert an.distance_to_cycle(runs, cycle).shape == (2, 40)


def test_tail_cycle():
    x = np.arange(100)[:, None] * np.ones((1, 3))
    tail = an.tail_cycle(x, 20.4, n_cycles=2)
    assert tail.shape == (41, 3)
    assert tail[0, 0] == 59
    with pytest.raises(ValueError):
        an.tail_cycle(x, 200)


def test_convergence_of_decaying_perturbations():
    period, n_frames, n_channels = 40, 80, 8
    cycle = orthogonal_cycle(period, n_channels)
    t = np.arange(n_frames)
    base = cycle[t % period]
    direction = np.zeros(n_channels)
    direction[2:] = 1.0  # orthogonal to the cycle
    direction *= np.sqrt(n_channels) / np.linalg.norm(direction)  # rms = 1
    tau, tol = 10.0, 0.15
    amplitudes = [2.0, 1.0, 0.1]
    runs = [base + a * np.exp(-t / tau)[:, None] * direction for a in amplitudes]
    runs.append(base + 0.5 * direction)  # never converges
    leaves = base + 0.0 * direction
    leaves[-5:] += 0.4 * direction  # converged early but leaves at the end
    runs.append(leaves)
    table = an.convergence(np.stack(runs), cycle, FPS, tolerance=tol)
    assert isinstance(table, pd.DataFrame)
    assert list(table.columns) == [
        "run", "initial_distance", "final_distance", "settle_frame", "settle_s", "converged",
    ]
    np.testing.assert_allclose(table["initial_distance"][:3], amplitudes)
    expected = [int(np.ceil(tau * np.log(a / tol))) for a in amplitudes[:2]] + [0]
    assert table["settle_frame"].tolist() == expected + [-1, -1]
    assert table["converged"].tolist() == [True, True, True, False, False]
    assert table["settle_s"][0] == pytest.approx(expected[0] / FPS)
    # within_s shorter than the slowest settle marks that run unconverged
    strict = an.convergence(np.stack(runs), cycle, FPS, tolerance=tol, within_s=0.5)
    assert strict["converged"].tolist() == [False, True, True, False, False]
    summary = an.convergence_summary(table)
    assert summary["n_runs"] == 5 and summary["n_converged"] == 3
    assert summary["fraction_converged"] == pytest.approx(0.6)
    assert summary["median_initial_distance"] == pytest.approx(0.5)
    assert summary["median_settle_s"] == pytest.approx(expected[1] / FPS)


# ----------------------------------------------------------------------------
def test_mean_squared_difference_zero_at_period():
    x = sine_channels(120, 30)
    msd = an.mean_squared_difference(x, 60)
    assert msd[0] == 0.0
    assert msd[30] == pytest.approx(0.0, abs=1e-20)
    assert msd[60] == pytest.approx(0.0, abs=1e-20)
    assert msd[15] > 0.5


@pytest.mark.parametrize(
    "n_frames, period_s",
    [
        (115, 1.1),  # training walk: ~2.6 cycles
        (2400, 1.1),  # 60 s generated walk
        (58, 0.7),  # short run, ~2 cycles
        (58, 58 / 1.5 / FPS),  # exactly 1.5 cycles
    ],
)
def test_estimate_period_known_sines(n_frames, period_s):
    rng = np.random.default_rng(1)
    x = sine_channels(n_frames, period_s * FPS, n_channels=10, phase0=0.3)
    x = x + 0.02 * rng.normal(size=x.shape)
    assert an.estimate_period(x, FPS) == pytest.approx(period_s, rel=0.01)


def test_estimate_period_parabolic_refinement_sub_frame():
    rng = np.random.default_rng(6)
    for period in (43.7, 30.3, 28.5):
        x = sine_channels(200, period, n_channels=10) + 0.01 * rng.normal(size=(200, 10))
        assert an.estimate_period(x, FPS) * FPS == pytest.approx(period, abs=0.1)


def test_estimate_period_prefers_full_stride_over_half_and_double():
    # legs in antiphase (swap at half a period) plus a trunk channel at twice the
    # frequency: the half-period repeat is partial, the full one exact.
    period = 44.0
    t = np.arange(130)
    w = 2 * np.pi / period
    x = np.column_stack([
        np.sin(w * t), -np.sin(w * t), np.cos(w * t), -np.cos(w * t),
        np.sin(2 * w * t), np.sin(2 * w * t + 1),
    ])
    assert an.estimate_period(x, FPS) == pytest.approx(period / FPS, rel=0.005)
    # a single channel at P/2 only: that is its period
    assert an.estimate_period(np.sin(2 * w * t), FPS) == pytest.approx(period / 2 / FPS, rel=0.005)


def test_estimate_period_nan_for_noise_and_constant():
    rng = np.random.default_rng(2)
    assert np.isnan(an.estimate_period(rng.normal(size=(200, 20)), FPS))
    assert np.isnan(an.estimate_period(np.ones((100, 4)), FPS))
    # period above max_period_s is not reported as something else
    x = sine_channels(400, 4.0 * FPS)
    assert np.isnan(an.estimate_period(x, FPS, max_period_s=3.0))


def test_spread_ratio_per_channel_with_constant_channel():
    rng = np.random.default_rng(3)
    training = rng.normal(size=(500, 4))
    training[:, 3] = 7.0  # constant channel
    generated = training * np.array([2.0, 1.0, 0.5, 1.0])
    generated[:, 3] = rng.normal(size=500)
    ratio = an.spread_ratio(generated, training)
    assert ratio.shape == (4,)
    np.testing.assert_allclose(ratio[:3], [2.0, 1.0, 0.5])
    assert np.isnan(ratio[3])
    # many runs are pooled
    ratio_runs = an.spread_ratio(np.stack([generated, generated]), training)
    np.testing.assert_allclose(ratio_runs[:3], [2.0, 1.0, 0.5])


# ----------------------------------------------------------------------------
@pytest.mark.parametrize("lag", [0.0, 0.1, 0.25, -0.3, 0.45])
def test_phase_lag_known_shift_noninteger_window(lag):
    period = 43.3
    t = np.arange(70)  # 1.6 cycles, non-integer number of periods
    a = 2.0 * np.sin(2 * np.pi * t / period + 0.4) + 1.0
    b = 0.5 * np.sin(2 * np.pi * (t - lag * period) / period + 0.4) - 3.0
    assert an.phase_lag(a, b, period) == pytest.approx(lag, abs=1e-9)
    assert an.phase_lag(b, a, period) == pytest.approx(-lag if lag != 0.0 else 0.0, abs=1e-9)


def test_phase_lag_half_cycle_wraps_to_minus_half():
    period = 40.0
    t = np.arange(120)
    a = np.sin(2 * np.pi * t / period)
    lag = an.phase_lag(a, -a, period)
    assert -0.5 <= lag < 0.5
    assert abs(abs(lag) - 0.5) < 1e-9


def test_phase_lag_over_time_and_resync():
    period, n_frames, shift_at, ramp = 40.0, 400, 100, 100
    t = np.arange(n_frames, dtype=float)
    # normal: b half a cycle behind a; at frame 100 the lag drops to 0 and recovers
    # linearly back to 0.5 over 100 frames (in sync within 0.1 from frame 180 on).
    lag_true = np.full(n_frames, 0.5)
    after = (t >= shift_at) & (t < shift_at + ramp)
    lag_true[after] = 0.5 * (t[after] - shift_at) / ramp
    a = np.sin(2 * np.pi * t / period)
    b = np.sin(2 * np.pi * (t / period - lag_true))
    series = an.phase_lag_over_time(a, b, period)
    assert series.shape == (n_frames,)
    assert np.isnan(series[:20]).all() and np.isnan(series[-19:]).all()
    assert np.abs(an._wrap_cycles(series[25:80] - 0.5)).max() < 1e-9
    assert abs(an._wrap_cycles(series[140] - lag_true[140])) < 0.03
    normal = an.phase_lag(a[:shift_at], b[:shift_at], period)
    assert abs(abs(normal) - 0.5) < 1e-9
    frames = an.resync_time(series, normal, shift_at, tolerance_cycles=0.1)
    assert 75 <= frames <= 85
    assert an.resync_time(series, normal, shift_at, tolerance_cycles=0.01) > frames


def test_resync_time_circular_and_never():
    series = np.array([0.5, 0.0, 0.1, 0.3, -0.47, 0.48, -0.49, np.nan])
    assert an.resync_time(series, 0.5, start_frame=1) == 3  # -0.47 is 0.03 from 0.5
    assert an.resync_time(series, 0.5, start_frame=1, stay_frames=2) == 3
    assert an.resync_time(np.array([0.5, 0.0, 0.0]), 0.5, start_frame=1) == -1


# ----------------------------------------------------------------------------
def test_step_sizes_max_step_and_training():
    x = np.arange(100)[:, None] * np.full((1, 4), 0.01)
    x[50:] += np.array([1.0, -1.0, 1.0, -1.0])  # jump of rms 1 (+0.01) at 49->50
    assert an.step_sizes(x).shape == (99,)
    assert an.max_step(x) == pytest.approx(np.sqrt(np.mean((0.01 + np.array([1, -1, 1, -1])) ** 2)))
    assert an.max_step(np.stack([x, 2 * x])).shape == (2,)
    # training: big jump only at the clip boundary
    clip_a = np.cumsum(np.full((30, 4), 0.1), axis=0)
    clip_b = 10.0 + np.cumsum(np.full((20, 4), 0.2), axis=0)
    frames = np.vstack([clip_a, clip_b])
    clip_index = np.repeat([0, 1], [30, 20])
    assert an.max_step(frames) > 5
    assert an.max_step_training(frames, clip_index) == pytest.approx(0.2)


def test_transition_time_by_distance_on_blended_cycles():
    period, n_frames, n_channels, switch = 40, 400, 8, 120
    t = np.arange(n_frames)
    walk = np.zeros((period, n_channels))
    walk[:, 0] = np.cos(2 * np.pi * np.arange(period) / period)
    walk[:, 1] = np.sin(2 * np.pi * np.arange(period) / period)
    run = np.zeros((period, n_channels))
    run[:, 2] = 2 * np.cos(2 * np.pi * np.arange(period) / period)
    run[:, 3] = 2 * np.sin(2 * np.pi * np.arange(period) / period)
    alpha = np.clip((t - switch) / 20.0, 0.0, 1.0)[:, None]  # 20-frame blend
    x = (1 - alpha) * walk[t % period] + alpha * run[t % period]
    distance = an.distance_to_cycle(x, run)
    # off-cycle part: (1-a)*walk (rms 1/sqrt(8)), plus (1-a)*run radially (2/sqrt(8))
    c = np.sqrt(1 + 4) / np.sqrt(n_channels)
    tol = 0.15
    expected = int(np.ceil(20 * (1 - tol / c)))
    assert an.transition_time(switch, distance=distance, tolerance=tol) == expected
    assert an.transition_time(switch, distance=distance, tolerance=1e-9) == 20
    assert an.transition_time(switch, distance=an.distance_to_cycle(x, walk), tolerance=tol) == -1
    with pytest.raises(ValueError):
        an.transition_time(switch)
    with pytest.raises(ValueError):
        an.transition_time(switch, distance=distance, labels=np.zeros(n_frames))


def test_transition_time_by_labels_with_flicker():
    labels = np.array(["walk"] * 100 + ["run", "walk", "run", "run", "walk"] + ["run"] * 95)
    assert an.transition_time(100, labels=labels, target="run") == 5
    assert an.transition_time(100, labels=labels, target="run", stay_frames=2) == 2
    assert an.transition_time(100, labels=labels, target="run", stay_frames=1) == 0
    assert an.transition_time(100, labels=labels, target="bend") == -1


def test_switch_level_and_hysteresis_loop():
    n = 200
    g_up = np.linspace(0, 1, n)
    up_labels = np.where(g_up >= 0.7, "run", "walk")
    up_labels[int(0.65 * n)] = "run"  # flicker before the real switch
    g_down = g_up[::-1]
    down_labels = np.where(g_down <= 0.3, "walk", "run")
    level_up = an.switch_level(g_up, up_labels, "walk", "run")
    level_down = an.switch_level(g_down, down_labels, "run", "walk")
    step = 1 / (n - 1)
    assert 0.7 <= level_up < 0.7 + step
    assert 0.3 - step < level_down <= 0.3
    assert an.hysteresis_width(level_up, level_down) == pytest.approx(0.4, abs=2 * step)
    assert an.switch_index(up_labels, "walk", "run") == int(np.argmax(g_up >= 0.7))
    # a run that opens with a few frames of the to-gait: the switch is after the walk
    opening = np.array(["run"] * 10 + ["walk"] * 50 + ["run"] * 40)
    assert an.switch_index(opening, "walk", "run", stay_frames=5) == 60
    assert an.switch_index(opening, "walk", "run") == 60
    # never on the from-gait, or never switching: NaN
    assert np.isnan(an.switch_level(g_up, np.full(n, "run"), "walk", "run"))
    assert np.isnan(an.switch_level(g_up, np.full(n, "walk"), "walk", "run"))
    assert an.hysteresis_width(0.5, 0.5) == 0.0


def test_bistable_range_from_hand_made_sweep():
    levels = np.round(np.linspace(0, 1, 11), 10)
    from_walk = np.where(levels < 0.7, "walk", "run")  # walk persists below 0.7
    from_run = np.where(levels > 0.3, "run", "walk")  # run persists above 0.3
    start_labels = np.column_stack([from_walk, from_run])
    mask = an.bistable_mask(start_labels, ("walk", "run"))
    np.testing.assert_array_equal(mask, (levels > 0.3) & (levels < 0.7))
    assert an.bistable_range(levels, start_labels, "walk", "run") == pytest.approx((0.4, 0.6))
    order = np.random.default_rng(4).permutation(11)
    assert an.bistable_range(levels[order], start_labels[order], "walk", "run") == pytest.approx(
        (0.4, 0.6)
    )
    # no hysteresis: both starts follow the level -> no bistable level
    same = np.where(levels < 0.5, "walk", "run")
    lo, hi = an.bistable_range(levels, np.column_stack([same, same]), "walk", "run")
    assert np.isnan(lo) and np.isnan(hi)
    with pytest.raises(ValueError):
        an.bistable_mask(start_labels, ("walk",))


def test_attractor_extent():
    t = np.linspace(0, 4 * np.pi, 200)
    pc1 = np.empty((2, 2, 200))
    pc1[0, 0] = np.sin(t)  # cycle: band [-1, 1]
    pc1[0, 1] = 3.0  # fixed point
    pc1[1, 0] = 2 + 0.5 * np.cos(t)
    pc1[1, 1] = -1.0
    low, high = an.attractor_extent(pc1)
    assert low.shape == high.shape == (2, 2)
    np.testing.assert_allclose(low, [[-1, 3], [1.5, -1]], atol=1e-3)
    np.testing.assert_allclose(high, [[1, 3], [2.5, -1]], atol=1e-3)


def test_path_spread():
    runs = np.stack([np.full((10, 5), c) for c in (0.0, 1.0, 3.0)])
    # pairs: |0-1|, |0-3|, |1-3| -> mean 2
    assert an.path_spread(runs) == pytest.approx(2.0)
    # spread that grows over time
    t = np.arange(10, dtype=float)[:, None]
    growing = np.stack([np.zeros((10, 5)), t * np.ones((1, 5))])
    np.testing.assert_allclose(an.path_spread_over_time(growing), np.arange(10))
    assert an.path_spread(np.stack([runs[0], runs[0]])) == 0.0
    with pytest.raises(ValueError):
        an.path_spread(runs[:1])


def test_closest_approach_and_deepest_pose():
    n, d = 61, 6
    direction = np.linspace(-1, 1, d)
    bend = np.sin(np.pi * np.arange(n) / (n - 1))[:, None] * direction  # down and up
    walk = np.random.default_rng(5).normal(size=(30, d))
    frames = np.vstack([walk, bend])
    clip_index = np.repeat([0, 2], [30, n])
    index, pose = an.deepest_pose(frames, clip_index, 2)
    assert index == 30 + 30  # the bottom of the bend, mid-clip
    np.testing.assert_allclose(pose, frames[index])
    assert an.rms_distance(pose, direction) < 0.01
    # by a channel: channel 0 deviates most at the bottom too
    assert an.deepest_pose(frames, clip_index, 2, depth=0)[0] == index
    # explicit depth values
    depth = np.zeros(len(frames))
    depth[40] = 1.0
    assert an.deepest_pose(frames, clip_index, 2, depth=depth)[0] == 40
    with pytest.raises(ValueError):
        an.deepest_pose(frames, clip_index, 7)
    # an interrupted bend only gets half way down: closest approach known
    run = 0.5 * bend[: n // 2]
    dist, frame = an.closest_approach(run, pose)
    assert frame == n // 2 - 1
    assert dist == pytest.approx(an.rms_distance(run[-1], pose))
    full_dist, _ = an.closest_approach(bend, pose)
    assert full_dist == pytest.approx(0.0, abs=1e-12)


def test_comes_to_rest_fixed_point_vs_cycle():
    t = np.arange(200)
    settle = (3.0 * np.exp(-t / 10.0))[:, None] * np.ones((1, 5))
    at_rest, step = an.comes_to_rest(settle, tail_frames=40, tolerance=0.02)
    assert at_rest and step < 1e-4
    cycle = sine_channels(200, 44, n_channels=5)
    moving, step = an.comes_to_rest(cycle, tail_frames=40)
    assert not moving and step > 0.1
    with pytest.raises(ValueError):
        an.comes_to_rest(cycle, tail_frames=500)
