"""The pipeline stages: read the previous artefacts, call the library, write one artefact.

Each function takes the experiment's config section (see :mod:`tdbn.experiments.config`) and
paths, and is what one Snakemake rule runs (through ``python -m tdbn <stage>``).
Progress goes to stderr, which the rule sends to its log file.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from typing import Any

import numpy as np

from tdbn.measures import analysis
from tdbn import artifacts
from tdbn.models.crbm import ConditionalRBM
from tdbn.motion.dataset import PARTS, build_dataset
from tdbn.files import atomic_directory, atomic_output
from tdbn.models.generator import Generator
from tdbn.models.trained import load_crbm, load_rbm
from tdbn.models.rbm import GaussianBernoulliRBM, TrainingDivergedError, block_mask
from tdbn.experiments.scenarios import compile_scenario, initial_past, scenario_seed


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def preprocess(section: dict[str, Any], root: str | Path, output: str | Path) -> Path:
    """CMU clips -> ``data.h5``."""
    data = build_dataset(root, section["clips"], section["control"], section["crbm"]["hidden"], section["fps"])
    log(f"{section['experiment']}: {len(data.angles)} frames at {data.fps:g} fps from "
        f"{len(data.clip_names)} clips ({', '.join(data.clip_names)}), {len(data.channels)} channels")
    return artifacts.write_artifact(
        output, "data", data.datasets(), section=section, inputs=data.inputs,
        attrs={"fps": data.fps, "source_fps": data.source_fps},
    )


@contextlib.contextmanager
def _naming(section: dict[str, Any]):
    """Say which experiment a diverging training run belongs to."""
    try:
        yield
    except TrainingDivergedError as exc:
        raise TrainingDivergedError(f"experiment {section['experiment']}: {exc}") from exc


def stage_seed(section: dict[str, Any], stage: str) -> int:
    """The seed of one stage's random draws, derived from the experiment's one seed."""
    return int(scenario_seed(section["seed"], stage).generate_state(1)[0])


def _training_params(spec: dict[str, Any]) -> dict[str, Any]:
    return {
        "learning_rate": spec["learning_rate"],
        "momentum": spec["momentum"],
        "weight_decay": spec["weight_decay"],
        "batch_size": spec["batch_size"],
        "n_epochs": spec["epochs"],
        "cd_k": spec["cd_k"],
    }


def train_rbm(section: dict[str, Any], data_path: str | Path, output: str | Path) -> Path:
    """``data.h5`` -> ``rbm.h5``: the block-sparse Gaussian RBM, trained by CD on single frames."""
    data = artifacts.read_artifact(data_path, "data")
    spec = section["rbm"]
    mask = block_mask(data["part"], spec["hidden_per_part"], n_parts=len(PARTS))
    model = GaussianBernoulliRBM(
        n_hidden=mask.shape[1], mask=mask, random_state=stage_seed(section, "rbm"), verbose=True,
        **_training_params(spec),
    )
    with _naming(section):
        model.fit(data["normalized"])
    log(f"{section['experiment']}: RBM {mask.shape[0]}x{mask.shape[1]}, {int(mask.sum())} edges, "
        f"final reconstruction error {model.reconstruction_error_[-1]:.4f}")
    return artifacts.write_artifact(
        output, "rbm",
        {
            "weights": model.weights_, "mask": model.mask_, "visible_bias": model.visible_bias_,
            "hidden_bias": model.hidden_bias_, "history/reconstruction_error": model.reconstruction_error_,
        },
        section=section, inputs=[data_path],
    )


def encode(section: dict[str, Any], data_path: str | Path, rbm_path: str | Path, output: str | Path) -> Path:
    """``data.h5`` + ``rbm.h5`` -> ``hidden.h5``: p(h = 1 | v) of every training frame."""
    data = artifacts.read_artifact(data_path, "data")
    hidden = load_rbm(rbm_path).transform(data["normalized"])
    log(f"{section['experiment']}: encoded {hidden.shape[0]} frames into {hidden.shape[1]} hidden units")
    return artifacts.write_artifact(output, "hidden", {"hidden": hidden}, section=section,
                                    inputs=[data_path, rbm_path])


def train_crbm(section: dict[str, Any], data_path: str | Path, hidden_path: str | Path,
               output: str | Path) -> Path:
    """``hidden.h5`` (+ clips and control of ``data.h5``) -> ``crbm.h5``."""
    data = artifacts.read_artifact(data_path, "data")
    hidden = artifacts.read_artifact(hidden_path, "hidden")["hidden"]
    spec = section["crbm"]
    control = data["control"] if data["control"].shape[1] else None
    model = ConditionalRBM(
        n_hidden=spec["hidden"], order=spec["order"], random_state=stage_seed(section, "crbm"), verbose=True,
        **_training_params(spec),
    )
    with _naming(section):
        model.fit(hidden, data["clip_index"], control)
    log(f"{section['experiment']}: CRBM order {spec['order']}, {spec['hidden']} top units "
        f"({'clamped control' if control is not None else 'free'}), final reconstruction error "
        f"{model.reconstruction_error_[-1]:.5f}")
    return artifacts.write_artifact(
        output, "crbm",
        {
            "autoregressive": model.autoregressive_, "weights": model.weights_,
            "visible_bias": model.visible_bias_, "hidden_bias": model.hidden_bias_,
            "history/reconstruction_error": model.reconstruction_error_,
        },
        section=section, inputs=[data_path, hidden_path],
    )


def generate(section: dict[str, Any], scenario: str, data_path: str | Path, rbm_path: str | Path,
             hidden_path: str | Path, crbm_path: str | Path, output: str | Path) -> Path:
    """The trained model -> ``generated/<scenario>.h5``: every run of one scenario."""
    data = artifacts.read_artifact(data_path, "data")
    hidden = artifacts.read_artifact(hidden_path, "hidden")["hidden"]
    rbm, crbm = load_rbm(rbm_path), load_crbm(crbm_path)
    spec = section["scenarios"][scenario]
    clip_names = list(data["clip_names"])
    period_frames = None
    if "phase_steps" in spec and spec["phase_steps"]["cycle"] in clip_names:
        cycle = data["normalized"][data["clip_index"] == clip_names.index(spec["phase_steps"]["cycle"])]
        period_frames = analysis.estimate_period(cycle, section["fps"]) * section["fps"]
    compiled = compile_scenario(scenario, spec, section, period_frames)
    seeds = scenario_seed(section["seed"], scenario).spawn(2)
    rng_start, rng_run = (np.random.default_rng(s) for s in seeds)
    past = initial_past(hidden, data["clip_index"], clip_names, compiled, crbm.order, rng_start)
    control = None if compiled.control.shape[2] == 0 else np.swapaxes(compiled.control, 0, 1)

    def engine() -> Generator:
        return Generator(rbm, crbm, past, mode=compiled.mode,
                         gibbs_iterations=section["generate"]["gibbs_iterations"], random_state=rng_run)

    extra: dict[str, Any] = {}
    attrs: dict[str, Any] = {} if period_frames is None else {"phase_period_frames": period_frames}
    clamp_schedule = None
    if "replay" in compiled.spec:
        # An unperturbed reference run, then the same run with one part replayed from it late.
        replay = compiled.spec["replay"]
        reference_hidden, reference_normalized = engine().run(compiled.n_frames, control)
        period_s = analysis.estimate_period(reference_normalized[0], section["fps"])
        if not np.isfinite(period_s):
            # an untrained or non-rhythmic model: fall back to the start clip's training period
            start = data["normalized"][data["clip_index"] == clip_names.index(compiled.start_clips[0])]
            period_s = analysis.estimate_period(start, section["fps"])
            log(f"{scenario}: the reference run is not periodic; using the training period {period_s:.3f} s")
        delay = int(round(replay["delay_cycles"] * period_s * section["fps"]))
        part_mask = np.repeat(np.arange(len(PARTS)) == PARTS.index(replay["part"]),
                              section["rbm"]["hidden_per_part"])

        def clamp_schedule(frame: int):
            if frame < replay["from_frame"] or frame - delay < 0:
                return None
            return part_mask, reference_hidden[:, frame - delay]

        extra["reference/hidden"] = reference_hidden
        extra["reference/angles"] = reference_normalized * data["std"] + data["mean"]
        attrs.update(replay_delay_frames=delay, reference_period_s=period_s)
    generated_hidden, normalized = engine().run(compiled.n_frames, control, clamp_schedule=clamp_schedule)
    log(f"{section['experiment']}/{scenario}: {compiled.runs} run(s) of {compiled.n_frames} frames, {compiled.mode}")
    return artifacts.write_artifact(
        output, "generated",
        {
            "hidden": generated_hidden,
            "angles": normalized * data["std"] + data["mean"],
            "control": compiled.control,
            "level": compiled.level,
            "motion": compiled.motion,
            "start_clip": np.array(compiled.start_clips),
            **extra,
        },
        section=section, inputs=[data_path, rbm_path, hidden_path, crbm_path],
        attrs={"scenario": {"name": scenario, **compiled.spec}, "seed": section["seed"], "mode": compiled.mode,
               **attrs},
    )


def analyse(section: dict[str, Any], data_path: str | Path, generated_paths: list[str | Path],
            output_dir: str | Path) -> Path:
    """``data.h5`` + ``generated/*.h5`` -> ``metrics/<table>.csv`` (written whole, then renamed)."""
    from tdbn.measures.metrics import Experiment, analyse as analyse_tables

    tables = analyse_tables(Experiment.load(data_path, generated_paths))
    with atomic_directory(output_dir) as tmp:
        for name, table in tables.items():
            table.to_csv(tmp / f"{name}.csv", index=False, float_format="%.6g")
    summary = tables["summary"]
    for row in summary.itertuples():
        log(f"{section['experiment']}: {row.metric} = {row.value:.4g}"
            + (f"  (target {row.target}: {'ok' if row.ok else 'MISSED'})" if row.target else ""))
    return Path(output_dir)


SWEEP_METRICS = ("walk_to_run_transition_frames", "run_to_walk_transition_frames",
                 "walk_to_run_complete_frames", "run_to_walk_complete_frames",
                 "walk_to_run_settle_frames", "run_to_walk_settle_frames",
                 "walk_to_run_max_step_over_training", "run_to_walk_max_step_over_training",
                 "walk_to_run_leap", "run_to_walk_leap",
                 "ramp_up_switch_level", "ramp_down_switch_level", "hysteresis_width")


def sweep_table(metrics_dirs: list[str | Path], output: str | Path) -> Path:
    """One row per variant of a control-unit sweep: its units and the switch and hysteresis metrics."""
    import pandas as pd

    rows = []
    for directory in metrics_dirs:
        directory = Path(directory)
        name = directory.parent.name
        summary = pd.read_csv(directory / "summary.csv").set_index("metric")["value"]
        units = int(name.rsplit("_units", 1)[1])
        rows.append({"variant": name, "control_units": units,
                     **{metric: summary.get(metric, float("nan")) for metric in SWEEP_METRICS}})
    table = pd.DataFrame(rows).sort_values("control_units")
    log(table.to_string(index=False))
    with atomic_output(output) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return Path(output)


def run(args: argparse.Namespace) -> int:
    """Dispatch ``python -m tdbn <stage>``."""
    if args.stage == "preprocess":
        preprocess(args.section, args.root, args.output)
    elif args.stage == "train-rbm":
        train_rbm(args.section, args.data, args.output)
    elif args.stage == "encode":
        encode(args.section, args.data, args.rbm, args.output)
    elif args.stage == "train-crbm":
        train_crbm(args.section, args.data, args.hidden, args.output)
    elif args.stage == "analyse":
        analyse(args.section, args.data, args.generated, args.output)
    elif args.stage == "generate":
        generate(args.section, args.scenario, args.data, args.rbm, args.hidden, args.crbm, args.output)
    else:  # pragma: no cover - argparse only offers known stages
        raise ValueError(f"unknown stage {args.stage}")
    return 0
