"""Every claim of chapter 5 as numbers: the analysis of one experiment's artefacts.

Reads ``data.h5`` and ``generated/*.h5`` of an experiment, composes the pure
functions of :mod:`tdbn.analysis` and returns tables: one ``summary`` table of
``metric, value, target, ok`` rows (what the issue notes quote) and detail
tables (one row per run, per level, ...). All distances are RMS over channels in
normalised angle space; frames are at the model rate.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from tdbn import analysis
from tdbn.artifacts import Artifact, read_artifact

# The training motions are short (1.5 to 3 cycles), so generated periods are
# compared after a settling transient and over a long stretch.
SETTLE_S = 2.0


class Experiment:
    """The training data and the generated scenarios of one experiment, normalised."""

    def __init__(self, data: Artifact, generated: dict[str, Artifact]):
        self.data = data
        self.generated = generated
        self.fps = float(data.attrs["fps"])
        self.mean, self.std = data["mean"], data["std"]
        self.training = data["normalized"]
        self.clip_index = data["clip_index"]
        self.clip_names = [str(n) for n in data["clip_names"]]

    @classmethod
    def load(cls, data_path: str | Path, generated_paths: list[str | Path]) -> "Experiment":
        generated = {}
        for path in generated_paths:
            artifact = read_artifact(path, "generated")
            generated[Path(path).stem] = artifact
        return cls(read_artifact(data_path, "data"), generated)

    def normalized(self, scenario: str) -> np.ndarray:
        """(R, T, D) generated angles of a scenario in normalised units."""
        return (self.generated[scenario]["angles"] - self.mean) / self.std

    def clip(self, name: str) -> np.ndarray:
        return self.training[self.clip_index == self.clip_names.index(name)]

    def labels(self, run: np.ndarray) -> np.ndarray:
        """Each frame labelled by its nearest training frame's clip."""
        return analysis.label_frames(run, self.training, self.clip_index, self.clip_names)

    def channel(self, name: str) -> int:
        return [str(c) for c in self.data["channels"]].index(name)


class Summary:
    """Rows of ``metric, value, target, ok``; ``ok`` is empty where there is no target."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def add(self, metric: str, value: float, target: str = "", check: Callable[[float], bool] | None = None) -> float:
        value = float(value)
        ok = "" if check is None else bool(check(value)) if math.isfinite(value) else False
        self.rows.append({"metric": metric, "value": value, "target": target, "ok": ok})
        return value

    def table(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=["metric", "value", "target", "ok"])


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
        summary.add("period_ratio", period / period_training, "within 10% of 1", lambda v: abs(v - 1) <= 0.10)
        ratio = analysis.spread_ratio(steady, walk)
        summary.add("spread_ratio_min", np.nanmin(ratio), ">= 0.5", lambda v: v >= 0.5)
        summary.add("spread_ratio_median", np.nanmedian(ratio))
        summary.add("spread_ratio_max", np.nanmax(ratio), "<= 1.5", lambda v: v <= 1.5)
        # neither dies down nor blows up: the last 10 s move as much as the first 10 s after settling
        window = int(10 * exp.fps)
        first = analysis.step_sizes(steady[:window]).mean()
        last = analysis.step_sizes(steady[-window:]).mean()
        summary.add("motion_last_over_first_10s", last / first, "within 0.8 to 1.25", lambda v: 0.8 <= v <= 1.25)
        _, nearest = analysis.nearest_frames(steady, walk)
        summary.add("nearest_training_rms_mean", nearest.mean(), "<= 0.5", lambda v: v <= 0.5)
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
        summary.add("perturbed_converged", stats["n_converged"], ">= 95 of 100",
                    lambda v: v >= 0.95 * stats["n_runs"])
        summary.add("perturbed_initial_distance_median", stats["median_initial_distance"], ">= 0.4",
                    lambda v: v >= 0.4)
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
    summary.add("shift_leap_over_max_before", leap / steps[: shift - 1].max(), "> 1 (a visible leap)",
                lambda v: v > 1.0)
    start = int(SETTLE_S * exp.fps) if shift > SETTLE_S * exp.fps + period_frames else 0
    normal = analysis.phase_lag(left[start:shift], right[start:shift], period_frames)
    summary.add("femur_lag_before_cycles", normal)
    p = int(round(period_frames))
    after = analysis.phase_lag(left[shift + 2 * p : shift + 3 * p], right[shift + 2 * p : shift + 3 * p],
                               period_frames)
    summary.add("femur_lag_two_cycles_after_cycles", after)
    off = abs(((after - normal) + 0.5) % 1.0 - 0.5)
    summary.add("femur_lag_error_two_cycles_after", off, "<= 0.1 cycle", lambda v: v <= 0.1)
    lag_series = analysis.phase_lag_over_time(left, right, period_frames)
    frames = analysis.resync_time(lag_series, normal, shift, tolerance_cycles=0.1)
    summary.add("resync_frames", frames)
    return summary.rows


# Each analysis and the scenarios it reads; an experiment gets every analysis whose
# scenarios it generated, so a user's own experiment is analysed by what it has.
ANALYSES: list[tuple[Callable[[Experiment], dict[str, pd.DataFrame]], tuple[str, ...]]] = [
    (walk_metrics, ("walk_long", "perturbed", "left_leg_shift")),
]


def analyse(exp: Experiment) -> dict[str, pd.DataFrame]:
    """All tables of one experiment: ``summary`` (every analysis's rows) and the detail tables."""
    tables: dict[str, pd.DataFrame] = {}
    summaries = []
    for function, scenarios in ANALYSES:
        if any(name in exp.generated for name in scenarios):
            result = function(exp)
            summaries.append(result.pop("summary"))
            tables.update(result)
    columns = ["metric", "value", "target", "ok"]
    tables["summary"] = pd.concat(summaries, ignore_index=True) if summaries else pd.DataFrame(columns=columns)
    return tables
