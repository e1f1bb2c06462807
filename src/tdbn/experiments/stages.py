"""The pipeline stages: read the previous artefacts, call the library, write one artefact.

Each function takes the experiment's config section (see :mod:`tdbn.experiments.config`) and
paths, and is what one Snakemake rule runs (through ``python -m tdbn <stage>``).
Progress goes to stderr, which the rule sends to its log file. Each stage imports
only what it uses: scikit-learn (the estimators) only in the training stages,
pandas only where a table or a period is computed, so that a light job starts in
a fraction of a second.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from tdbn import artifacts
from tdbn.errors import TrainingDivergedError
from tdbn.experiments.config import (MIN_TRAINING_WINDOWS, TDBN_MODELS, check_section, control_units,
                                     hidden_units_of_parts, model_of, setting_error)
from tdbn.motion.dataset import PARTS, DatasetError, build_dataset
from tdbn.files import atomic_directory, atomic_output
from tdbn.models.generator import Generator, generator_order
from tdbn.models.trained import load_crbm, load_model, load_rbm, start_states
from tdbn.experiments.scenarios import Scenario, ScenarioError, compile_scenario, initial_past, scenario_seed
from tdbn.experiments.cells import dotted_value, skeleton_name, stage_keys




def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def preprocess(section: dict[str, Any], root: str | Path, output: str | Path,
               skeleton: str | Path | None = None) -> Path:
    """Clips -> ``data.h5``, and the first clip's skeleton written to ``skeleton`` (default beside it):
    its ASF copied, or the hierarchy of its BVH file (with one frame at rest).

    ``data.h5`` names the copy and records the held root pose (attributes ``skeleton``,
    ``skeleton_sha256``, ``root_pose``), so that a trained experiment is read without the CMU
    files; a BVH clip's ``provenance`` file is recorded as ``clip_provenance``.
    """
    import json
    import os
    import shutil

    from tdbn.motion.acclaim import AcclaimError
    from tdbn.motion.bvh import BvhError
    from tdbn.motion.root import root_pose

    _clip_files(section, root)
    output = Path(output)
    skeleton = output.with_name(skeleton_name(section)) if skeleton is None else Path(skeleton)
    if skeleton.suffix != Path(skeleton_name(section)).suffix:
        raise setting_error(section, "clips[0]", section["clips"][0].get("bvh") or section["clips"][0].get("asf"),
                            f"its skeleton is written as {skeleton_name(section)}, not {skeleton.name}")
    try:
        data = build_dataset(root, section["clips"], section["control"], control_units(section), section["fps"],
                             root_motion=section["root"], parts=section.get("parts", "cmu_asf"))
    except (AcclaimError, BvhError, DatasetError) as exc:  # the message names the file and the clip
        raise setting_error(section, "clips", [c["name"] for c in section["clips"]], str(exc)) from exc
    provenance = _clip_provenance(section)
    log(f"{section['experiment']}: {len(data.angles)} frames at {data.fps:g} fps from "
        f"{len(data.clip_names)} clips ({', '.join(data.clip_names)}), {len(data.channels)} channels")
    pose = root_pose(data.skeleton, data.roots, source=", ".join(Path(f).name for f in data.inputs
                                                                 if f.suffix.lower() in (".amc", ".bvh")))
    first = section["clips"][0]
    with atomic_output(skeleton) as tmp:
        if "bvh" in first:
            from tdbn.motion.bvh import bvh_text, read_bvh

            like = read_bvh(first["bvh"])
            Path(tmp).write_text(bvh_text(like, [], np.zeros((1, 0)), None, like.frame_time))
            source = first["bvh"]
        else:
            source = Path(root) / first["asf"]  # present and checked by _clip_files
            shutil.copyfile(source, tmp)
    log(f"{section['experiment']}: skeleton of {source} written to {skeleton}; {pose.describe()}")
    attrs = {"fps": data.fps, "source_fps": data.source_fps,
             "skeleton": os.path.relpath(skeleton, output.parent),
             "skeleton_sha256": artifacts.sha256_file(skeleton),
             "root_pose": {"height": pose.height, "rotation": list(pose.rotation)}}
    if provenance:
        attrs["clip_provenance"] = json.dumps(provenance, sort_keys=True)
    return artifacts.write_artifact(
        output, "data", data.datasets(), section=section, inputs=data.inputs,
        settings_sha256=stage_keys(section)["data.h5"], attrs=attrs,
    )


def _clip_provenance(section: dict[str, Any]) -> dict[str, Any]:
    """clip name -> what its ``provenance`` file says made its BVH file (checked against its ``sha256``)."""
    import json

    out = {}
    for i, clip in enumerate(section["clips"]):
        if "provenance" not in clip:
            continue
        try:
            record = json.loads(Path(clip["provenance"]).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise setting_error(section, f"clips[{i}].provenance", clip["provenance"],
                                f"not a readable JSON file ({exc})") from None
        if not isinstance(record, dict) or record.get("sha256") != clip["sha256"]:
            raise setting_error(section, f"clips[{i}].provenance", clip["provenance"],
                                f"it does not record the SHA-256 {clip['sha256']} of {clip.get('bvh')}: make the "
                                "BVH file and its provenance again")
        out[clip["name"]] = {"file": clip.get("bvh"), **record}
    return out


@contextlib.contextmanager
def _naming(section: dict[str, Any], part: str):
    """A diverging training run as one line naming the learning rate to lower (``part``: rbm or crbm)."""
    try:
        yield
    except TrainingDivergedError as exc:
        rate = section[part]["learning_rate"]
        raise setting_error(section, f"{part}.learning_rate", rate,
                            f"{exc}: lower {part}.learning_rate (e.g. to {rate / 10:g})") from exc


def _clip_files(section: dict[str, Any], root: str | Path) -> None:
    """Every clip's files (ASF and AMC under the CMU root, or a BVH file) present and matching their
    pins, else one line naming the clip's key."""
    from tdbn.motion import cmu

    for i, clip in enumerate(section["clips"]):
        keys = (("bvh", "sha256"),) if "bvh" in clip else (("asf", "asf_sha256"), ("amc", "sha256"))
        for key, pin in keys:
            try:
                if key == "bvh" and not Path(clip[key]).is_file():
                    raise cmu.DataSourceError(f"{clip[key]}: missing BVH file (a path from the project folder); "
                                              "make it first, e.g. with its rule")
                path = Path(clip[key]) if key == "bvh" else cmu.require(Path(root), clip[key], None)
            except cmu.DataSourceError as exc:
                raise setting_error(section, f"clips[{i}].{key}", clip[key], str(exc)) from exc
            try:
                if clip.get(pin):
                    cmu.verify(path, clip[pin])
            except cmu.DataSourceError as exc:
                raise setting_error(section, f"clips[{i}].{pin}", clip[pin], str(exc)) from exc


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
        "precision": spec["precision"],
    }


def balanced_rows(clip_index: np.ndarray) -> np.ndarray:
    """The rows of the training frames that give every clip as many frames as the longest one:
    each clip's rows in order, repeated from its start until that count (``rbm.balance_clips``).
    A clip of 58 frames beside one of 115 is seen twice per epoch, less one frame."""
    clips = [np.flatnonzero(clip_index == clip) for clip in np.unique(clip_index)]
    longest = max(len(rows) for rows in clips)
    return np.concatenate([np.resize(rows, longest) for rows in clips])


def _parts_of(data) -> set[str]:
    """The parts with channels in ``data.h5``."""
    return {PARTS[index] for index in np.unique(data["part"])}


def train_rbm(section: dict[str, Any], data_path: str | Path, output: str | Path) -> Path:
    """``data.h5`` -> ``rbm.h5``: the block-sparse Gaussian RBM, trained by CD on single frames."""
    from tdbn.models.training import CDSettings, block_mask, fit_rbm  # numpy + BLAS: no scikit-learn

    data = artifacts.read_artifact(data_path, "data")
    spec = section["rbm"]
    mask = block_mask(data["part"], hidden_units_of_parts(spec, _parts_of(data)), n_parts=len(PARTS))
    if spec["mask"] == "dense":  # the ablation: every angle sees every hidden unit
        mask = np.ones_like(mask)
    settings = CDSettings(n_hidden=mask.shape[1], random_state=stage_seed(section, "rbm"), verbose=True,
                          visible_std=spec["visible_std"], persistent=spec["persistent"],
                          sparsity_target=spec["sparsity_target"], sparsity_cost=spec["sparsity_cost"],
                          **_training_params(spec))
    frames = np.asarray(data["normalized"], dtype=np.float64)
    if spec["balance_clips"]:
        frames = frames[balanced_rows(data["clip_index"])]
        log(f"{section['experiment']}: rbm.balance_clips: {len(frames)} training frames, every clip as many as the longest")
    # data.h5's angles are finite float64 by construction: the estimator's input checks would
    # only cost the scikit-learn import (GaussianBernoulliRBM.fit runs the same fit_rbm)
    with _naming(section, "rbm"):
        model = SimpleNamespace(**fit_rbm(settings, frames, mask))
    log(f"{section['experiment']}: RBM {mask.shape[0]}x{mask.shape[1]}, {int(mask.sum())} edges, "
        f"final reconstruction error {model.reconstruction_error_[-1]:.4f}")
    return artifacts.write_artifact(
        output, "rbm",
        {
            "weights": model.weights_, "mask": model.mask_, "visible_bias": model.visible_bias_,
            "hidden_bias": model.hidden_bias_, "visible_std": model.visible_std_,
            "history/reconstruction_error": model.reconstruction_error_,
        },
        section=section, inputs=[data_path], settings_sha256=stage_keys(section)["rbm.h5"],
    )


def encode(section: dict[str, Any], data_path: str | Path, rbm_path: str | Path, output: str | Path) -> Path:
    """``data.h5`` + ``rbm.h5`` -> ``hidden.h5``: p(h = 1 | v) of every training frame."""
    data = artifacts.read_artifact(data_path, "data")
    hidden = load_rbm(rbm_path).transform(data["normalized"])
    log(f"{section['experiment']}: encoded {hidden.shape[0]} frames into {hidden.shape[1]} hidden units")
    return artifacts.write_artifact(output, "hidden", {"hidden": hidden}, section=section,
                                    inputs=[data_path, rbm_path], settings_sha256=stage_keys(section)["hidden.h5"])


def _training_windows(section: dict[str, Any], part: str, clip_index: np.ndarray, order: int) -> np.ndarray:
    """The CRBM windows of the clips, or one line naming ``<part>.order`` when there are none (a warning when few)."""
    from tdbn.models.training import training_windows

    windows = training_windows(clip_index, order)
    if windows.size == 0:
        raise setting_error(section, f"{part}.order", order,
                            f"no clip is longer than {part}.order frames: lower {part}.order or use longer clips")
    if windows.size < MIN_TRAINING_WINDOWS:
        log(f"warning: experiment {section['experiment']}: {part}.order = {order}: the clips give "
            f"{windows.size} training windows, fewer than {MIN_TRAINING_WINDOWS}: the model sees little motion; "
            f"use longer clips (or a lower {part}.order)")
    return windows


def _taylor_settings(section: dict[str, Any], part: str, visible_units: str):
    """A Taylor CRBM layer's training settings from the section's block ``part`` (``visible_crbm`` or ``crbm2``)."""
    from tdbn.models.training import CDSettings

    spec = section[part]
    return CDSettings(
        n_hidden=spec["hidden"], order=spec["order"], learning_rate=spec["learning_rate"],
        autoregressive_learning_rate=spec["autoregressive_learning_rate"], momentum=spec["momentum"],
        weight_decay=spec["weight_decay"], batch_size=spec["batch_size"], n_epochs=spec["epochs"], cd_k=spec["cd_k"],
        visible_units=visible_units, random_state=stage_seed(section, part), verbose=True, precision=spec["precision"])


def _taylor_datasets(model) -> dict[str, np.ndarray]:
    """A Taylor CRBM layer's datasets (``control_to_hidden`` only with a control)."""
    datasets = {"weights": model.weights_, "autoregressive": model.autoregressive_,
                "past_to_hidden": model.past_to_hidden_, "visible_bias": model.visible_bias_,
                "hidden_bias": model.hidden_bias_, "history/reconstruction_error": model.reconstruction_error_}
    if model.control_to_hidden_.shape[0]:
        datasets["control_to_hidden"] = model.control_to_hidden_
    return datasets


def train_crbm(section: dict[str, Any], data_path: str | Path, hidden_path: str | Path | None,
               output: str | Path, rbm_path: str | Path | None = None) -> Path:
    """``hidden.h5`` (+ clips and control of ``data.h5``) -> ``crbm.h5``.

    With ``model: visible_crbm`` or ``taylor_2layer`` a Taylor CRBM (block ``visible_crbm``)
    is trained on the normalised angles of ``data.h5`` instead (``hidden_path`` is None),
    the control an input of its hidden units. With ``model: tdbn_ar`` the CRBM is the
    TDBN's, and ``crbm.h5`` adds ``visible_autoregressive``, fitted against ``rbm_path``'s
    reconstruction of the frames.
    """
    from tdbn.models.training import CDSettings, fit_crbm, fit_taylor_crbm, fit_visible_autoregressive  # no sklearn

    model = model_of(section)
    data = artifacts.read_artifact(data_path, "data")
    control = data["control"] if data["control"].shape[1] else None
    if model not in TDBN_MODELS:
        settings = _taylor_settings(section, "visible_crbm", "gaussian")
        windows = _training_windows(section, "visible_crbm", data["clip_index"], settings.order)
        with _naming(section, "visible_crbm"):
            fitted = SimpleNamespace(**fit_taylor_crbm(settings, np.asarray(data["normalized"], dtype=np.float64),
                                                       windows, control))
        log(f"{section['experiment']}: Taylor CRBM on the angles, order {settings.order}, {settings.n_hidden} hidden "
            f"units, {0 if control is None else control.shape[1]} control inputs, final reconstruction error "
            f"{fitted.reconstruction_error_[-1]:.5f}")
        return artifacts.write_artifact(
            output, "crbm", _taylor_datasets(fitted), section=section, inputs=[data_path], attrs={"model": model},
            settings_sha256=stage_keys(section)["crbm.h5"])
    states = artifacts.read_artifact(hidden_path, "hidden")["hidden"]
    spec = section["crbm"]
    settings = CDSettings(n_hidden=spec["hidden"], order=spec["order"], random_state=stage_seed(section, "crbm"),
                          verbose=True, history_noise=spec["history_noise"],
                          history_noise_final=spec["history_noise_final"], **_training_params(spec))
    windows = _training_windows(section, "crbm", data["clip_index"], spec["order"])
    with _naming(section, "crbm"):  # the hidden states are float64 in [0, 1] by construction
        fitted = SimpleNamespace(**fit_crbm(settings, np.asarray(states, dtype=np.float64), windows, control))
    log(f"{section['experiment']}: CRBM order {spec['order']}, {spec['hidden']} top units "
        f"({'clamped control' if control is not None else 'free'}), final reconstruction error "
        f"{fitted.reconstruction_error_[-1]:.5f}")
    extra, inputs = {}, [data_path, hidden_path]
    if model == "tdbn_ar":
        if rbm_path is None:
            raise setting_error(section, "model", model, "the visible autoregressive term needs rbm.h5 (--rbm)")
        decoded = load_rbm(rbm_path).decode(states)
        extra["visible_autoregressive"] = fit_visible_autoregressive(
            decoded, np.asarray(data["normalized"], dtype=np.float64), windows, spec["order"],
            section["visible_autoregressive"]["weight_decay"])
        inputs.append(rbm_path)
        log(f"{section['experiment']}: visible autoregressive term, largest |weight| "
            f"{np.abs(extra['visible_autoregressive']).max():.4f}")
    return artifacts.write_artifact(
        output, "crbm",
        {
            "autoregressive": fitted.autoregressive_, "weights": fitted.weights_,
            "visible_bias": fitted.visible_bias_, "hidden_bias": fitted.hidden_bias_,
            "history/reconstruction_error": fitted.reconstruction_error_, **extra,
        },
        section=section, inputs=inputs, attrs={"model": model} if model != "tdbn" else None,
        settings_sha256=stage_keys(section)["crbm.h5"],
    )


def train_crbm2(section: dict[str, Any], data_path: str | Path, crbm_path: str | Path, output: str | Path) -> Path:
    """``data.h5`` + ``crbm.h5`` -> ``crbm2.h5`` (``model: taylor_2layer``): the second CRBM (block
    ``crbm2``) on the first layer's hidden probabilities of every frame."""
    from tdbn.models.training import fit_taylor_crbm
    from tdbn.models.taylor_conditionals import TaylorTwoLayerConditionals

    data = artifacts.read_artifact(data_path, "data")
    control = data["control"] if data["control"].shape[1] else None
    stack = TaylorTwoLayerConditionals()
    stack.first_ = load_crbm(crbm_path)
    hidden = stack.first_hidden(data["normalized"], data["clip_index"], control)
    settings = _taylor_settings(section, "crbm2", "binary")
    windows = _training_windows(section, "crbm2", data["clip_index"], settings.order)
    with _naming(section, "crbm2"):
        fitted = SimpleNamespace(**fit_taylor_crbm(settings, hidden, windows, control))
    log(f"{section['experiment']}: second CRBM on {hidden.shape[1]} first-layer units, order {settings.order}, "
        f"{settings.n_hidden} hidden units, final reconstruction error {fitted.reconstruction_error_[-1]:.5f}")
    return artifacts.write_artifact(
        output, "crbm", _taylor_datasets(fitted), section=section, inputs=[data_path, crbm_path],
        attrs={"model": "taylor_2layer", "layer": 2}, settings_sha256=stage_keys(section)["crbm2.h5"])


def generate(section: dict[str, Any], scenario: str, data_path: str | Path, rbm_path: str | Path | None,
             hidden_path: str | Path | None, crbm_path: str | Path, output: str | Path,
             crbm2_path: str | Path | None = None) -> Path:
    """The trained model -> ``generated/<scenario>.h5``: every run of one scenario (:func:`generate_runs`).


    A baseline's state is its own (``states_of``: the normalised angles for the visible
    CRBM, with the first hidden layer for the two-layer model, after the RBM's code for
    the TDBN with a visible autoregressive term): its past starts from the training
    frames' states, and ``hidden`` holds the states.
    """
    data = artifacts.read_artifact(data_path, "data")
    rbm, crbm = load_model(crbm_path, rbm_path, crbm2_path)
    hidden = None if hidden_path is None else artifacts.read_artifact(hidden_path, "hidden")["hidden"]
    datasets, attrs = generate_runs(section, scenario, data, rbm, crbm, hidden)
    runs, frames = datasets["hidden"].shape[:2]
    log(f"{section['experiment']}/{scenario}: {runs} run(s) of {frames} frames, {attrs['mode']}")
    return artifacts.write_artifact(
        output, "generated", datasets,
        section=section, inputs=[p for p in (data_path, rbm_path, hidden_path, crbm_path, crbm2_path) if p is not None],
        attrs=attrs, settings_sha256=stage_keys(section)[f"generated/{scenario}.h5"],
    )


def generate_runs(section: dict[str, Any], scenario: str, data: artifacts.Artifact, rbm, crbm,
                  hidden: np.ndarray | None, compiled: Scenario | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Every run of one scenario: the datasets and root attributes of its ``generated/<scenario>.h5``.

    ``hidden`` (T, H): hidden.h5's states of the training frames (None for the Taylor models
    on the angles); the runs start from the model's states of those frames
    (:func:`~tdbn.models.trained.start_states`). The random draws derive from
    ``section["seed"]`` and the scenario's name. ``compiled``: the scenario already
    compiled (the Python API's schedule or control array, without ``phase_steps``); default
    ``section["scenarios"][scenario]``, compiled here.
    """
    control_of_frames = data["control"] if data["control"].shape[1] else None
    states, probabilities = start_states(rbm, crbm, data["normalized"], data["clip_index"], control_of_frames, hidden)
    spec = section["scenarios"][scenario] if compiled is None else compiled.spec
    clip_names = list(data["clip_names"])
    period_frames = None
    if compiled is None and "phase_steps" in spec and spec["phase_steps"]["cycle"] in clip_names:
        from tdbn.measures import analysis

        cycle = data["normalized"][data["clip_index"] == clip_names.index(spec["phase_steps"]["cycle"])]
        period_frames = analysis.estimate_period(cycle, section["fps"]) * section["fps"]
    seeds = scenario_seed(section["seed"], scenario).spawn(2)
    rng_start, rng_run = (np.random.default_rng(s) for s in seeds)
    try:
        if compiled is None:
            compiled = compile_scenario(scenario, spec, section, period_frames)
        past = initial_past(states, data["clip_index"], clip_names, compiled, generator_order(crbm), rng_start,
                            clip=probabilities)
    except (ScenarioError, DatasetError) as exc:
        raise setting_error(section, f"scenarios.{scenario}", spec, str(exc)) from exc
    control = None if compiled.control.shape[2] == 0 else np.swapaxes(compiled.control, 0, 1)

    iterations = {"visible_crbm": section["visible_crbm"], "taylor_2layer": section["crbm2"]}.get(
        model_of(section), section["generate"])["gibbs_iterations"]

    def engine() -> Generator:
        return Generator(rbm, crbm, past, mode=compiled.mode, gibbs_iterations=iterations, random_state=rng_run,
                         precision=section["generate"]["precision"])

    extra: dict[str, Any] = {}
    attrs: dict[str, Any] = {} if period_frames is None else {"phase_period_frames": period_frames}
    clamp_schedule = None
    if "replay" in compiled.spec:
        # An unperturbed reference run, then the same run with one part replayed from it late.
        from tdbn.measures import analysis

        replay = compiled.spec["replay"]
        reference_hidden, reference_normalized = engine().run(compiled.n_frames, control)
        period_s = analysis.estimate_period(reference_normalized[0], section["fps"])
        if not np.isfinite(period_s):
            # an untrained or non-rhythmic model: fall back to the start clip's training period
            start = data["normalized"][data["clip_index"] == clip_names.index(compiled.start_clips[0])]
            period_s = analysis.estimate_period(start, section["fps"])
            if not np.isfinite(period_s):
                raise setting_error(section, f"scenarios.{scenario}.replay.delay_cycles", replay["delay_cycles"],
                                    f"a delay in cycles needs a period, and neither the reference run nor the "
                                    f"start clip {compiled.start_clips[0]} ({len(start)} frames) has one: give "
                                    f"that clip a full cycle or more")
            log(f"{scenario}: the reference run is not periodic; using the training period {period_s:.3f} s")
        delay = int(round(replay["delay_cycles"] * period_s * section["fps"]))
        # the part's units of the state: its hidden units (the TDBN's models) or its angle channels
        units = np.zeros(states.shape[1], bool)
        if model_of(section) in TDBN_MODELS:
            counts = hidden_units_of_parts(section["rbm"], _parts_of(data))
            units[: sum(counts)] = np.repeat(np.arange(len(PARTS)) == PARTS.index(replay["part"]), counts)
        else:
            units[: len(data["part"])] = data["part"] == PARTS.index(replay["part"])
        part_mask = units

        def clamp_schedule(frame: int):
            if frame < replay["from_frame"] or frame - delay < 0:
                return None
            return part_mask, reference_hidden[:, frame - delay]

        extra["reference/hidden"] = reference_hidden
        extra["reference/angles"] = reference_normalized * data["std"] + data["mean"]
        attrs.update(replay_delay_frames=delay, reference_period_s=period_s)
    generated_hidden, normalized = engine().run(compiled.n_frames, control, clamp_schedule=clamp_schedule)
    if not np.isfinite(normalized).all():  # a model whose closed loop is unstable: say which setting, write nothing
        frame = int(np.flatnonzero(~np.isfinite(normalized).all(axis=(0, 2)))[0])
        key = {"tdbn_ar": "visible_autoregressive.weight_decay"}.get(model_of(section), "model")
        raise setting_error(section, key, dotted_value(section, key),
                            f"scenario {scenario}: the generated motion leaves the finite numbers at frame {frame}: "
                            f"the model's closed loop is unstable; change this setting")
    datasets = {
        "hidden": generated_hidden,
        "angles": normalized * data["std"] + data["mean"],
        "control": compiled.control,
        "level": compiled.level,
        "motion": compiled.motion,
        "start_clip": np.array(compiled.start_clips),
        **extra,
    }
    return datasets, {"scenario": {"name": scenario, **compiled.spec}, "seed": section["seed"],
                      "mode": compiled.mode, **attrs}


def analyse(section: dict[str, Any], data_path: str | Path, generated_paths: list[str | Path],
            output_dir: str | Path, asf_path: str | Path | None = None, rbm_path: str | Path | None = None) -> Path:
    """``data.h5`` + ``generated/*.h5`` (+ the ASF, + ``rbm.h5`` of a model with a bottom RBM)
    -> ``metrics/<table>.csv`` (written whole, then renamed).

    Without ``asf_path`` the skeleton is the copy ``data.h5`` names (the preprocess stage's).
    """
    from tdbn.measures.metrics import Experiment, analyse as analyse_tables
    from tdbn.models.trained import skeleton_path

    if asf_path is None:
        asf_path = skeleton_path(artifacts.read_artifact(data_path, "data"))
    tables = analyse_tables(Experiment.load(data_path, generated_paths, asf_path, rbm_path))
    with atomic_directory(output_dir) as tmp:
        for name, table in tables.items():
            table.to_csv(tmp / f"{name}.csv", index=False, float_format="%.6g")
    summary = tables["summary"]
    for row in summary.itertuples():
        log(f"{section['experiment']}: {row.metric} = {row.value:.4g}"
            + (f"  (target {row.target}: {'ok' if row.ok else 'MISSED'})" if row.target else ""))
    return Path(output_dir)


def run(args: argparse.Namespace) -> int:
    """Dispatch ``python -m tdbn <stage>``, after the checks of the DAG's start (the files' too, with a root)."""
    check_section(args.section, getattr(args, "root", None))
    if args.stage == "preprocess":
        preprocess(args.section, args.root, args.output, args.skeleton)
    elif args.stage == "train-rbm":
        train_rbm(args.section, args.data, args.output)
    elif args.stage == "encode":
        encode(args.section, args.data, args.rbm, args.output)
    elif args.stage == "train-crbm":
        train_crbm(args.section, args.data, args.hidden, args.output, args.rbm)
    elif args.stage == "train-crbm2":
        train_crbm2(args.section, args.data, args.crbm, args.output)
    elif args.stage == "analyse":
        analyse(args.section, args.data, args.generated, args.output, args.asf, args.rbm)
    elif args.stage == "generate":
        generate(args.section, args.scenario, args.data, args.rbm, args.hidden, args.crbm, args.output, args.crbm2)
    else:  # pragma: no cover - argparse only offers known stages
        raise ValueError(f"unknown stage {args.stage}")
    return 0
