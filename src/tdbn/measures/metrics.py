"""Every claim of chapter 5 as numbers: the analysis of one experiment's artefacts.

Reads ``data.h5`` and ``generated/*.h5`` of an experiment, composes the pure
functions of :mod:`tdbn.measures.analysis` and returns tables: one ``summary`` table of
``metric, value, target, ok`` rows (the targets are the claims of
:data:`tdbn.measures.catalogue.CLAIMS`) and detail tables (one row per run, per level, ...). All distances are RMS over channels in
normalised angle space; frames are at the model rate.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tdbn.artifacts import Artifact, read_artifact
from tdbn.measures import analysis, fidelity
from tdbn.measures.catalogue import (
    AMPLITUDE_BAND,
    BEND_REACH,
    CLAIMS,
    CLAIMS_GROUP,
    FIDELITY_GROUP,
    HELD_WALK_LABELLED,
    HELD_WALK_TAIL_S,
    SUMMARY_COLUMNS,
    Claim,
    ANALYSES,
    analyses_for,
)
from tdbn.motion.dataset import segment_starts

if TYPE_CHECKING:
    import pandas as pd

# The training motions are short (1.5 to 3 cycles), so generated periods are
# compared after a settling transient and over a long stretch.
SETTLE_S = 2.0


class Experiment:
    """The training data and the generated scenarios of one experiment, normalised."""

    def __init__(self, data: Artifact, generated: dict[str, Artifact], skeleton=None, rbm=None):
        self.data = data
        self.skeleton = skeleton  # the ASF Skeleton, for measures of placed motion (root: velocity)
        self.rbm = rbm  # the bottom RBM (rbm.h5) of a model that has one, for its roundtrip
        self.generated = generated
        self.fps = float(data.attrs["fps"])
        self.mean, self.std = data["mean"], data["std"]
        self.training = data["normalized"]
        self.clip_index = data["clip_index"]
        self.clip_names = [str(n) for n in data["clip_names"]]
        # channels that move in training (a constant channel is 0 in every normalised frame)
        self.moving = self.training.std(axis=0) > 1e-6
        self._normalized: dict[str, np.ndarray] = {}

    @classmethod
    def load(cls, data_path: str | Path, generated_paths: list[str | Path],
             asf_path: str | Path | None = None, rbm_path: str | Path | None = None) -> "Experiment":
        generated = {}
        for path in generated_paths:
            artifact = read_artifact(path, "generated")
            generated[Path(path).stem] = artifact
        skeleton = None
        if asf_path is not None:
            from tdbn.motion.bvh import read_skeleton

            skeleton = read_skeleton(asf_path)
        rbm = None
        if rbm_path is not None:
            from tdbn.models.trained import load_rbm

            rbm = load_rbm(rbm_path)
        return cls(read_artifact(data_path, "data"), generated, skeleton, rbm)

    def normalized(self, scenario: str) -> np.ndarray:
        """(R, T, D) generated angles of a scenario in normalised units (computed once;
        read-only, since every analysis and figure shares it)."""
        if scenario not in self._normalized:
            normalized = (self.generated[scenario]["angles"] - self.mean) / self.std
            normalized.flags.writeable = False
            self._normalized[scenario] = normalized
        return self._normalized[scenario]

    def clip(self, name: str) -> np.ndarray:
        return self.training[self.clip_index == self.clip_names.index(name)]

    def labels(self, run: np.ndarray) -> np.ndarray:
        """Each frame labelled by its nearest training frame's clip."""
        return analysis.label_frames(run, self.training, self.clip_index, self.clip_names)

    def channel(self, name: str) -> int:
        return [str(c) for c in self.data["channels"]].index(name)


class Summary:
    """Rows of ``metric, value, target, ok, group``; ``ok`` is empty where there is no target."""

    def __init__(self, group: str = CLAIMS_GROUP) -> None:
        self.rows: list[dict[str, Any]] = []
        self.group = group

    def add(self, metric: str, value: float, claim: Claim | None = None) -> float:
        """A row of ``metric``; with ``claim`` its target and whether the value meets it."""
        value = float(value)
        target, ok = ("", "") if claim is None else (claim.target, claim.holds(value))
        self.rows.append({"metric": metric, "value": value, "target": target, "ok": ok, "group": self.group})
        return value

    def table(self) -> pd.DataFrame:
        import pandas as pd
        return pd.DataFrame(self.rows, columns=SUMMARY_COLUMNS)


def walk_metrics(exp: Experiment) -> dict[str, pd.DataFrame]:
    """Limit cycle, period, spread, closeness and limb re-synchronisation (thesis 5.2)."""
    summary = Summary()
    tables: dict[str, pd.DataFrame] = {}
    settle = int(SETTLE_S * exp.fps)
    walk = exp.clip("walk")
    period_training = analysis.estimate_period(walk, exp.fps)
    summary.add("period_training_s", period_training)

    if "walk_long" in exp.generated:
        long_run = exp.normalized("walk_long")[0]
        steady = long_run[settle:]
        period = analysis.estimate_period(steady, exp.fps, max_period_s=3.0)
        summary.add("period_generated_s", period)
        summary.add("period_ratio", period / period_training, CLAIMS["period_ratio"])
        ratio = analysis.spread_ratio(steady, walk)
        # no target: the narrowest swings (thorax, neck, under 3 degrees) are mostly trend and
        # stride-to-stride noise in a three-cycle clip; the fidelity group's periodic ratio replaces it
        summary.add("spread_ratio_min", np.nanmin(ratio))
        summary.add("spread_ratio_median", np.nanmedian(ratio))
        summary.add("spread_ratio_max", np.nanmax(ratio), CLAIMS["spread_ratio_max"])
        moving = np.isfinite(ratio)
        summary.add("spread_channels_within_half_to_1_5", int(np.sum((ratio[moving] >= 0.5) & (ratio[moving] <= 1.5))))
        summary.add("spread_channels_moving", int(moving.sum()))
        # neither dies down nor blows up: the last 10 s move as much as the first 10 s after settling
        window = int(10 * exp.fps)
        first = analysis.step_sizes(steady[:window]).mean()
        last = analysis.step_sizes(steady[-window:]).mean()
        summary.add("motion_last_over_first_10s", last / first, CLAIMS["motion_last_over_first_10s"])
        _, nearest = analysis.nearest_frames(steady, walk)
        summary.add("nearest_training_rms_mean", nearest.mean(), CLAIMS["nearest_training_rms_mean"])
        summary.add("max_step", analysis.max_step(steady))
        summary.add("max_step_training", analysis.max_step_training(exp.training, exp.clip_index))
        # the unperturbed limit cycle: the settled long walk (many cycles)
        cycle = long_run[-int(10 * exp.fps):]
    else:
        cycle = walk

    if "perturbed" in exp.generated:
        runs = exp.normalized("perturbed")
        table = analysis.convergence(runs, cycle, exp.fps, tolerance=0.15, within_s=2.0)
        tables["perturbed"] = table
        stats = analysis.convergence_summary(table)
        summary.add("perturbed_runs", stats["n_runs"])
        summary.add("perturbed_converged", stats["n_converged"],
                    CLAIMS["perturbed_converged"].counting(stats["n_runs"]))
        summary.add("perturbed_initial_distance_median", stats["median_initial_distance"],
                    CLAIMS["perturbed_initial_distance_median"])
        summary.add("perturbed_final_distance_max", stats["max_final_distance"])

    if "left_leg_shift" in exp.generated:
        summary.rows.extend(left_leg_rows(exp))
    tables["summary"] = summary.table()
    return tables


def left_leg_rows(exp: Experiment) -> list[dict[str, Any]]:
    """The leap at the shift and the femurs' return to their normal phase relation."""
    summary = Summary()
    artifact = exp.generated["left_leg_shift"]
    spec = json.loads(artifact.attrs["scenario"])
    shift = spec["replay"]["from_frame"]
    run = exp.normalized("left_leg_shift")[0]
    period_frames = float(artifact.attrs["reference_period_s"]) * exp.fps
    left, right = run[:, exp.channel("lfemur.rx")], run[:, exp.channel("rfemur.rx")]
    steps = analysis.step_sizes(run)
    summary.add("shift_frame", shift)
    summary.add("shift_period_frames", period_frames)
    leap = steps[shift - 1]
    summary.add("shift_leap_step", leap)
    summary.add("shift_leap_over_max_before", leap / steps[: shift - 1].max(),
                CLAIMS["shift_leap_over_max_before"])
    start = int(SETTLE_S * exp.fps) if shift > SETTLE_S * exp.fps + period_frames else 0
    normal = analysis.phase_lag(left[start:shift], right[start:shift], period_frames)
    summary.add("femur_lag_before_cycles", normal)
    p = int(round(period_frames))
    after = analysis.phase_lag(left[shift + 2 * p : shift + 3 * p], right[shift + 2 * p : shift + 3 * p],
                               period_frames)
    summary.add("femur_lag_two_cycles_after_cycles", after)
    off = abs(((after - normal) + 0.5) % 1.0 - 0.5)
    summary.add("femur_lag_error_two_cycles_after", off, CLAIMS["femur_lag_error_two_cycles_after"])
    lag_series = analysis.phase_lag_over_time(left, right, period_frames)
    frames = analysis.resync_time(lag_series, normal, shift, tolerance_cycles=0.1)
    summary.add("resync_frames", frames)
    return summary.rows


ROOT_WINDOW_S = 10.0  # the generated walk's pace: its first 10 s


def root_metrics(exp: Experiment) -> dict[str, pd.DataFrame]:
    """``root: velocity``: the generated walk's pace against the training walk's.

    Both motions are placed by :func:`tdbn.motion.root.place_root` (the root integrated
    from its channels); pace is the root's horizontal path length per second. The feet
    are measured in the fidelity group (:func:`fidelity_metrics`). Nothing without root
    channels.
    """
    from tdbn.motion import root

    summary = Summary()
    channels = [str(c) for c in exp.data["channels"]]
    if not root.split_root_channels(channels)[1]:
        return {"summary": summary.table()}
    if exp.skeleton is None:
        raise ValueError("the root metrics of a root: velocity experiment need the skeleton (analyse --asf)")

    def pace(angles: np.ndarray) -> float:
        _, _, track = root.place_root(exp.skeleton, channels, angles)
        return root.path_length(exp.skeleton, track) / ((len(angles) - 1) / exp.fps)

    training = exp.data["angles"][exp.clip_index == exp.clip_names.index("walk")]
    generated = exp.generated["walk_long"]["angles"][0, : int(ROOT_WINDOW_S * exp.fps)]
    pace_training, pace_generated = pace(training), pace(generated)
    summary.add("root_pace_training", pace_training)
    summary.add("root_pace_generated", pace_generated)
    summary.add("root_pace_ratio", pace_generated / pace_training, CLAIMS["root_pace_ratio"])
    return {"summary": summary.table()}


FIDELITY_GAITS = ("walk", "run")  # the clips a held scenario is measured against


def held_gait(exp: Experiment, scenario: str) -> str | None:
    """The gait (a clip of :data:`FIDELITY_GAITS`) a mean-field scenario holds from its first
    frame to its last, started from that gait's clip; None if it holds no one gait."""
    artifact = exp.generated[scenario]
    spec = _spec(exp, scenario)
    # the generated file's spec has every setting, the schema's defaults too (initial_noise 0)
    if artifact.attrs["mode"] != "mean_field" or any(spec.get(k) for k in ("sweep", "replay", "initial_noise")):
        return None
    start = str(artifact["start_clip"][0])
    holds = {segment.get("hold") for segment in spec.get("schedule", [{"hold": start}])}
    return start if holds == {start} and start in FIDELITY_GAITS else None


def _harmonic_period(x: np.ndarray, fps: float) -> float:
    """The gait period in frames of normalised frames (NaN if they do not repeat)."""
    return analysis.estimate_period(x, fps, max_period_s=3.0) * fps


def joint_columns(exp: Experiment) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The joint-angle columns (the root channels of ``root: velocity`` left out), those of
    them that move in training, and the root columns."""
    from tdbn.motion import root

    joints, root_columns = root.split_root_channels([str(c) for c in exp.data["channels"]])
    joints = np.array(joints)
    return joints, joints[exp.moving[joints]], root_columns


def periodic_ratio(exp: Experiment, gait: str, normalized_td: np.ndarray,
                   degrees_td: np.ndarray) -> tuple[fidelity.AmplitudeRatio, float, float]:
    """A generated stretch of ``gait`` (the same frames normalised and in degrees) against its
    training clip: the periodic amplitude ratio of the joint angles (:func:`joint_columns`),
    each motion at its own period (found on the moving joint angles, normalised), and the
    two periods in frames. A stretch that does not repeat has NaN ratios (and misses)."""
    joints, angle_columns, _ = joint_columns(exp)
    in_clip = exp.clip_index == exp.clip_names.index(gait)
    training_degrees = exp.data["angles"][in_clip][:, joints]
    period_training = _harmonic_period(exp.training[in_clip][:, angle_columns], exp.fps)
    period = _harmonic_period(normalized_td[:, angle_columns], exp.fps)
    if np.isfinite(period):
        ratio = fidelity.periodic_amplitude_ratio(training_degrees, period_training, degrees_td[:, joints], period)
    else:
        amplitude = fidelity.periodic_amplitude(training_degrees, period_training)
        ratio = fidelity.AmplitudeRatio(amplitude, np.full(len(joints), np.nan),
                                        amplitude >= fidelity.MIN_PERIODIC_STD_DEGREES)
    return ratio, period_training, period


def held_walk_metrics(exp: Experiment, scenario: str = "walk_held") -> dict[str, pd.DataFrame]:
    """A walk held stays a walk: the last :data:`~tdbn.measures.catalogue.HELD_WALK_TAIL_S`
    of ``walk_held`` (when it holds the walk, :func:`held_gait`), its median periodic
    amplitude ratio over the training walk (:func:`periodic_ratio`; NaN when the tail no
    longer repeats: the walk has died) and, where the experiment has other clips, the share
    of its frames labelled walk; ``walk_held_stays_walk`` is 1 when both meet their bounds
    (the claim's note)."""
    summary = Summary()
    if scenario in exp.generated and held_gait(exp, scenario) == "walk":
        frames = int(HELD_WALK_TAIL_S * exp.fps)
        tail = exp.normalized(scenario)[0, -frames:]
        ratio, period_training, period = periodic_ratio(exp, "walk", tail,
                                                        exp.generated[scenario]["angles"][0, -frames:])
        summary.add(f"{scenario}_tail_period_ratio", period / period_training)
        median = summary.add(f"{scenario}_tail_amplitude_ratio_median", ratio.summary()["median"])
        stays = bool(median >= AMPLITUDE_BAND[0])  # NaN: False
        if len(exp.clip_names) > 1:
            share = summary.add(f"{scenario}_tail_walk_fraction",
                                analysis.fraction_labelled(exp.labels(tail), "walk"))
            stays = stays and share >= HELD_WALK_LABELLED
        summary.add(f"{scenario}_stays_walk", float(stays), CLAIMS["walk_held_stays_walk"])
    return {"summary": summary.table()}


def fidelity_metrics(exp: Experiment) -> dict[str, pd.DataFrame]:
    """The fidelity group: each held scenario's steady second half against its gait's training clip.

    Per scenario ``s`` of the catalogue's fidelity analysis that holds one gait
    (:func:`held_gait`), on the joint angles (the root channels of ``root: velocity`` left
    out), with :mod:`tdbn.measures.fidelity`: ``npss_<s>`` and the power spectra in
    normalised units, on windows of the training clip's length (``power_spectrum_kl_<s>``
    is KL(generated || training), ``power_spectrum_kl_reverse_<s>`` the other way); the
    periodic amplitude ratio in degrees, each motion at its own period; with root
    channels, the feet of the placed motion (skating share and slide speed per foot, the
    ratio of the worse foot). ``rbm_roundtrip_*``: every training frame through the bottom
    RBM, the root channels kept true. Detail table ``periodic_amplitude``: one row per
    scenario and channel.
    """
    import pandas as pd

    summary = Summary(FIDELITY_GROUP)
    channels = [str(c) for c in exp.data["channels"]]
    joints, angle_columns, root_columns = joint_columns(exp)
    degrees = exp.data["angles"]
    feet = bool(root_columns) and exp.skeleton is not None
    unit_m = fidelity.metres_per_unit(exp.skeleton.units["length"]) if feet else float("nan")
    training_rows: set[str] = set()
    amplitude_rows = []

    def once(metric: str, value: float) -> None:
        if metric not in training_rows:
            training_rows.add(metric)
            summary.add(metric, value)

    def training_name(measure: str, gait: str) -> str:
        return f"{measure}_training" if gait == "walk" else f"{measure}_training_{gait}"

    def skating_and_sliding(angles: np.ndarray) -> tuple[float, np.ndarray]:
        """The skating share and each foot's slide speed of a motion (T, C) of the model's channels."""
        tracks = fidelity.foot_tracks(exp.skeleton, channels, angles)
        return (fidelity.foot_skating_share(tracks, exp.fps, unit_m),
                fidelity.foot_slide_speeds(tracks, exp.fps, unit_m))

    for scenario in ANALYSES["fidelity"]:
        if scenario not in exp.generated or (gait := held_gait(exp, scenario)) is None:
            continue
        in_clip = exp.clip_index == exp.clip_names.index(gait)
        training = exp.training[in_clip]
        steady = fidelity.steady_half(exp.normalized(scenario)[0])
        steady_degrees = fidelity.steady_half(exp.generated[scenario]["angles"][0])
        spectrum_training = fidelity.power_spectrum(training[:, angle_columns])
        once(training_name("power_spectrum_entropy", gait), fidelity.power_spectrum_entropy(spectrum_training))
        if len(steady) >= len(training):
            generated = fidelity.windows(steady[:, angle_columns], len(training))
            spectrum = fidelity.power_spectrum(generated)
            spectral = {"npss": fidelity.npss(training[:, angle_columns], generated),
                        "power_spectrum_entropy": fidelity.power_spectrum_entropy(spectrum),
                        "power_spectrum_kl": fidelity.power_spectrum_kl(spectrum, spectrum_training),
                        "power_spectrum_kl_reverse": fidelity.power_spectrum_kl(spectrum_training, spectrum)}
        else:  # a half shorter than the training clip holds no window to compare
            spectral = dict.fromkeys(("npss", "power_spectrum_entropy", "power_spectrum_kl",
                                      "power_spectrum_kl_reverse"), float("nan"))
        for measure, value in spectral.items():
            summary.add(f"{measure}_{scenario}", value)

        ratio, period_training, period = periodic_ratio(exp, gait, steady, steady_degrees)
        once(f"period_training_{gait}_frames", period_training)
        summary.add(f"period_{scenario}_frames", period)
        stats = ratio.summary()
        summary.add(f"periodic_amplitude_ratio_min_{scenario}", stats["min"],
                    CLAIMS["periodic_amplitude_ratio_min_{scenario}"])
        summary.add(f"periodic_amplitude_ratio_median_{scenario}", stats["median"])
        summary.add(f"periodic_amplitude_ratio_max_{scenario}", stats["max"],
                    CLAIMS["periodic_amplitude_ratio_max_{scenario}"])
        summary.add(f"periodic_amplitude_channels_{scenario}", stats["channels"])
        for k, column in enumerate(joints):
            amplitude_rows.append({"scenario": scenario, "gait": gait, "channel": channels[column],
                                   "training_degrees": ratio.training[k], "generated_degrees": ratio.generated[k],
                                   "ratio": ratio.ratio[k], "included": bool(ratio.included[k])})

        if feet:
            share_training, speeds_training = skating_and_sliding(degrees[in_clip])
            share, speeds = skating_and_sliding(steady_degrees)
            once(training_name("foot_skating_share", gait), share_training)
            summary.add(f"foot_skating_share_{scenario}", share,
                        CLAIMS["foot_skating_share_{scenario}"].above(share_training))
            once(training_name("foot_slide_speed", gait), float(np.mean(speeds_training)))
            summary.add(f"foot_slide_speed_{scenario}", float(np.mean(speeds)))
            summary.add(f"foot_slide_speed_ratio_{scenario}", fidelity.foot_slide_speed_ratio(speeds, speeds_training),
                        CLAIMS["foot_slide_speed_ratio_{scenario}"])

    if exp.rbm is not None:
        decoded = fidelity.rbm_roundtrip(exp.rbm, exp.training) * exp.std + exp.mean
        decoded[:, root_columns] = degrees[:, root_columns]  # the true root
        error = decoded[:, angle_columns] - degrees[:, angle_columns]
        summary.add("rbm_roundtrip_rms_degrees", float(np.sqrt(np.mean(error ** 2))))
        if feet:
            walk = exp.clip_index == exp.clip_names.index("walk")
            summary.add("rbm_roundtrip_foot_slide_speed_ratio", fidelity.foot_slide_speed_ratio(
                skating_and_sliding(decoded[walk])[1], skating_and_sliding(degrees[walk])[1]))
    tables = {"summary": summary.table()}
    if amplitude_rows:
        tables["periodic_amplitude"] = pd.DataFrame(amplitude_rows)
    return tables


def analyse(exp: Experiment) -> dict[str, pd.DataFrame]:
    """All tables of one experiment: ``summary`` (the rows of every analysis of
    :data:`~tdbn.measures.catalogue.ANALYSES` whose scenarios it has) and the detail tables."""
    import pandas as pd
    tables: dict[str, pd.DataFrame] = {}
    summaries = []
    for name in analyses_for(exp.generated):
        result = _ANALYSIS_FUNCTIONS[name](exp)
        summaries.append(result.pop("summary"))
        tables.update(result)
    tables["summary"] = (pd.concat(summaries, ignore_index=True) if summaries
                         else pd.DataFrame(columns=SUMMARY_COLUMNS))
    return tables


def _spec(exp: Experiment, scenario: str) -> dict[str, Any]:
    return json.loads(exp.generated[scenario].attrs["scenario"])


def _final_label(exp: Experiment, run: np.ndarray) -> str:
    """The gait a run ends on: the majority label of its last second."""
    return str(analysis.majority_label(exp.labels(run[-int(exp.fps):])))


# The thesis's complete transition: within this RMS (normalised, moving channels) of the
# new gait's held cycle, for at least this fraction of the remaining frames.
COMPLETE_TOLERANCE = 0.2
STAY_FRACTION = 0.9
# The leap is the largest one-channel step in this many frames after a switch.
LEAP_FRAMES = 40


def held_cycle(exp: Experiment, gait: str) -> np.ndarray | None:
    """(P, D) the gait's own steady cycle as the model generates it held in that gait:
    the second half of the longest first segment holding ``gait`` from its own clip
    (the shipped ``walk_held`` and ``run_held`` hold 10 s; else e.g. run_to_walk's three
    seconds of running for walk_to_run), None if no scenario has one."""
    best, cycle = 0, None
    for name, artifact in exp.generated.items():
        spec = _spec(exp, name)
        if artifact.attrs["mode"] != "mean_field" or "schedule" not in spec:
            continue
        if spec["schedule"][0].get("hold") != gait or spec.get("start") != gait:
            continue
        end = segment_starts(spec, exp.fps)[1] if len(spec["schedule"]) > 1 else len(exp.normalized(name)[0])
        if end > best:
            best, cycle = end, exp.normalized(name)[0, end // 2 : end]
    return cycle


def leap_over_training(exp: Experiment, run: np.ndarray, switch: int, gaits: tuple[str, ...]) -> float:
    """The largest one-channel step (moving channels) in the ``LEAP_FRAMES`` frames after a
    switch, over the largest within the training clips of ``gaits``."""
    after = run[max(switch - 1, 0) : switch + LEAP_FRAMES, exp.moving]
    training = max(analysis.max_channel_step(exp.clip(gait)[:, exp.moving]) for gait in gaits)
    return analysis.max_channel_step(after) / training


def switch_rows(exp: Experiment, scenario: str, tolerance: float = 0.15) -> list[dict[str, Any]]:
    """An abrupt switch: the first gait before it, the time to the new gait, no leap.

    The motion is on a gait when its frames are nearest to that gait's training clip
    (the project's one labelling); the label switch ends when the labels stay on the new
    gait to the end of the run. The complete transition (the thesis's claim) ends at the
    first frame from which the motion stays, for ``STAY_FRACTION`` of the remaining
    frames, within ``COMPLETE_TOLERANCE`` of the new gait's held cycle (:func:`held_cycle`).
    How long the run takes to settle within ``tolerance`` of its own final cycle is
    reported beside them. In stochastic mode the frames are sampled, so neither the
    settling, the complete transition nor the step size has a target there.
    """
    stochastic = exp.generated[scenario].attrs["mode"] == "stochastic"
    summary = Summary()
    spec = _spec(exp, scenario)
    switch = segment_starts(spec, exp.fps)[1]
    before, after = spec["schedule"][0]["hold"], spec["schedule"][1]["hold"]
    largest_training_step = analysis.max_step_training(exp.training, exp.clip_index)
    for number, run in enumerate(exp.normalized(scenario)):
        name = scenario if number == 0 else f"{scenario}[{number}]"
        labels = exp.labels(run)
        summary.add(f"{name}_before_fraction_{before}", analysis.fraction_labelled(labels, before, slice(0, switch)),
                    CLAIMS["{run}_before_fraction_{gait}"])
        frames = analysis.transition_time(switch, labels=labels, target=after)
        if stochastic:  # sampled frames flicker between labels; reported, no target
            summary.add(f"{name}_transition_frames", frames)
        else:
            summary.add(f"{name}_transition_frames", frames, CLAIMS["{run}_transition_frames"])
        summary.add(f"{name}_end_fraction_{after}", analysis.fraction_labelled(labels, after,
                    slice(-int(exp.fps), None)), CLAIMS["{run}_end_fraction_{gait}"])
        if stochastic:
            continue
        cycle = run[-int(2 * exp.fps):]  # the new gait's settled cycle: this run's last 2 s
        distance = analysis.distance_to_cycle(run[None], cycle)[0]
        summary.add(f"{name}_settle_frames", analysis.transition_time(switch, distance=distance,
                                                                      tolerance=tolerance))
        held = held_cycle(exp, after)
        if held is not None:
            distance = analysis.distance_to_cycle(run[None, :, exp.moving], held[:, exp.moving])[0]
            summary.add(f"{name}_complete_frames",
                        analysis.transition_time(switch, distance=distance, tolerance=COMPLETE_TOLERANCE,
                                                 fraction=STAY_FRACTION),
                        CLAIMS["{run}_complete_frames"])
        summary.add(f"{name}_max_step_over_training", analysis.max_step(run) / largest_training_step)
        summary.add(f"{name}_leap", leap_over_training(exp, run, switch, (before, after)), CLAIMS["{run}_leap"])
    return summary.rows


def sweep_table(exp: Experiment, scenario: str = "bifurcation_sweep") -> pd.DataFrame:
    """One row per run of the sweep: level, start gait, the gait it ends on."""
    import pandas as pd
    artifact = exp.generated[scenario]
    runs = exp.normalized(scenario)
    levels = artifact["level"][:, -1]
    return pd.DataFrame({
        "level": levels,
        "start": [str(s) for s in artifact["start_clip"]],
        "final": [_final_label(exp, run) for run in runs],
    })


def bistable(table: pd.DataFrame, walk: str = "walk", run: str = "run") -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Levels, (L, 2) final labels (started from walk, from run), and the bistable range."""
    levels = np.unique(table["level"].to_numpy())
    finals = np.array([[table[(table.level == level) & (table.start == start)]["final"].iloc[0]
                        for start in (walk, run)] for level in levels])
    return levels, finals, analysis.bistable_range(levels, finals, walk, run)


def gait_metrics(exp: Experiment) -> dict[str, pd.DataFrame]:
    """Gait switches, hysteresis, the bistable range and stochastic spread (thesis 5.3)."""
    summary = Summary()
    tables: dict[str, pd.DataFrame] = {}
    settle = int(SETTLE_S * exp.fps)
    for gait in ("walk", "run"):
        summary.add(f"period_training_{gait}_s", analysis.estimate_period(exp.clip(gait), exp.fps))
    for scenario in ("walk_to_run", "run_to_walk"):
        if scenario in exp.generated:
            summary.rows.extend(switch_rows(exp, scenario))
            run = exp.normalized(scenario)[0]
            spec = _spec(exp, scenario)
            first, second = spec["schedule"][0]["hold"], spec["schedule"][1]["hold"]
            switch = segment_starts(spec, exp.fps)[1]
            summary.add(f"{scenario}_period_{first}_s", analysis.estimate_period(run[settle // 2:switch], exp.fps))
            summary.add(f"{scenario}_period_{second}_s", analysis.estimate_period(run[-settle * 2:], exp.fps))
    levels_up = {}
    for scenario, (source, target) in (("ramp_up", ("walk", "run")), ("ramp_down", ("run", "walk"))):
        if scenario in exp.generated:
            run = exp.normalized(scenario)[0]
            level = exp.generated[scenario]["level"][0]
            levels_up[scenario] = summary.add(f"{scenario}_switch_level",
                                              analysis.switch_level(level, exp.labels(run), source, target,
                                                                    fraction=STAY_FRACTION))
    if len(levels_up) == 2:
        summary.add("hysteresis_width", analysis.hysteresis_width(levels_up["ramp_up"], levels_up["ramp_down"]),
                    CLAIMS["hysteresis_width"])
    if "bifurcation_sweep" in exp.generated:
        table = sweep_table(exp)
        tables["bifurcation_sweep"] = table
        levels, _, (low, high) = bistable(table)
        summary.add("bistable_low", low)
        summary.add("bistable_high", high)
        summary.add("bistable_width", high - low if np.isfinite(low) else 0.0)
        if len(levels_up) == 2:
            # agreement: the bistable range lies between the ramps' switch levels, to one grid step
            step = float(np.min(np.diff(levels)))
            agrees = (np.isfinite(low) and levels_up["ramp_down"] - step <= low
                      and high <= levels_up["ramp_up"] + step)
            summary.add("bistable_range_agrees_with_ramps", float(agrees), CLAIMS["bistable_range_agrees_with_ramps"])
    if "transitions_stochastic" in exp.generated:
        summary.add("stochastic_path_spread", analysis.path_spread(exp.normalized("transitions_stochastic")),
                    CLAIMS["stochastic_path_spread"])
        summary.rows.extend(switch_rows(exp, "transitions_stochastic"))
    tables["summary"] = summary.table()
    return tables


def first_asked(motion_t: np.ndarray, name: str, after: int = 0) -> int:
    """First frame from ``after`` on whose control asks for motion ``name`` (a hold's switch
    or a ramp's first frame), from a generated file's per-frame ``motion`` labels (T,)."""
    return after + int(np.flatnonzero(motion_t[after:] == name)[0])


def bend_metrics(exp: Experiment) -> dict[str, pd.DataFrame]:
    """How far each bend scenario gets into the bend, and that it ends running (thesis 5.4)."""
    import pandas as pd
    summary = Summary()
    tables: dict[str, pd.DataFrame] = {}
    deepest_index, deepest = analysis.deepest_pose(exp.training, exp.clip_index, exp.clip_names.index("bend"))
    summary.add("bend_deepest_training_frame", deepest_index)
    rows = []
    for scenario in ("bend_complete", "bend_interrupted_mid", "bend_interrupted_early"):
        if scenario not in exp.generated:
            continue
        run = exp.normalized(scenario)[0]
        labels = exp.labels(run)
        asked = exp.generated[scenario]["motion"][0]
        bend_start = first_asked(asked, "bend")
        run_start = first_asked(asked, "run", bend_start)
        closest, frame = analysis.closest_approach(run, deepest)
        rows.append({"scenario": scenario, "bend_start_frame": bend_start, "run_start_frame": run_start,
                     "closest_to_deepest": closest, "closest_frame": frame,
                     "frames_in_bend": analysis.frames_in(labels, "bend"),
                     "walk_before_fraction": analysis.fraction_labelled(labels, "walk", slice(0, bend_start)),
                     "run_last_second_fraction": analysis.fraction_labelled(labels, "run",
                                                                            slice(-int(exp.fps), None))})
        summary.add(f"{scenario}_closest_to_deepest", closest, CLAIMS.get(f"{scenario}_closest_to_deepest"))
        summary.add(f"{scenario}_frames_in_bend", rows[-1]["frames_in_bend"])
        summary.add(f"{scenario}_walk_before_fraction", rows[-1]["walk_before_fraction"],
                    CLAIMS["{scenario}_walk_before_fraction"])
        summary.add(f"{scenario}_run_last_second_fraction", rows[-1]["run_last_second_fraction"],
                    CLAIMS["{scenario}_run_last_second_fraction"])
    if len(rows) == 3:
        closest = [row["closest_to_deepest"] for row in rows]
        summary.add("bend_order_complete_mid_early", float(closest[0] < closest[1] < closest[2]),
                    CLAIMS["bend_order_complete_mid_early"])
    if "bend_from_every_phase" in exp.generated:
        tables["bend_from_every_phase"] = every_phase_table(exp, deepest)
        summary.rows.extend(every_phase_rows(tables["bend_from_every_phase"]))
    if "bend_hold" in exp.generated:
        at_rest, step = analysis.comes_to_rest(exp.normalized("bend_hold")[0], tail_frames=int(exp.fps))
        summary.add("bend_hold_tail_max_step", step)
        summary.add("bend_hold_comes_to_rest", float(at_rest), CLAIMS["bend_hold_comes_to_rest"])
    tables["bend"] = pd.DataFrame(rows)
    tables["summary"] = summary.table()
    return tables


def every_phase_table(exp: Experiment, deepest: np.ndarray, scenario: str = "bend_from_every_phase") -> pd.DataFrame:
    """One row per run of the bend entered from every walk phase: its switch frame, how
    close it gets to the deepest bend pose, and whether it ends running."""
    import pandas as pd
    motion = exp.generated[scenario]["motion"]
    rows = []
    for number, run in enumerate(exp.normalized(scenario)):
        switch = first_asked(motion[number], "bend")
        closest, frame = analysis.closest_approach(run, deepest)
        rows.append({"run": number, "bend_start_frame": switch, "closest_to_deepest": closest,
                     "closest_frame": frame,
                     "run_last_second_fraction": analysis.fraction_labelled(exp.labels(run), "run",
                                                                            slice(-int(exp.fps), None))})
    return pd.DataFrame(rows)


def every_phase_rows(table: pd.DataFrame) -> list[dict[str, Any]]:
    """How many of the phase runs reach the bend and how many end running."""
    summary = Summary()
    runs = len(table)
    summary.add("bend_from_every_phase_runs", runs)
    summary.add("bend_from_every_phase_reached", int(np.sum(table["closest_to_deepest"] <= BEND_REACH)),
                CLAIMS["bend_from_every_phase_reached"].counting(runs))
    summary.add("bend_from_every_phase_closest_max", table["closest_to_deepest"].max())
    summary.add("bend_from_every_phase_end_running", int(np.sum(table["run_last_second_fraction"] >= 0.9)),
                CLAIMS["bend_from_every_phase_end_running"].counting(runs))
    return summary.rows


# the function of each analysis of the catalogue
_ANALYSIS_FUNCTIONS = {"walk": walk_metrics, "root": root_metrics, "gait": gait_metrics, "bend": bend_metrics,
                       "held_walk": held_walk_metrics, "fidelity": fidelity_metrics}
