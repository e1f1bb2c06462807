"""The configuration: loading, schema validation and per-experiment sections.

Snakemake validates ``config.yaml`` itself at start-up (``snakemake.utils.validate``);
this module gives the library and the tests the same checks without Snakemake, and
builds the *section* of one experiment that a stage is run with: the global keys
(``seed``, ``fps``) and the experiment's keys with the shared ``defaults`` and the
schema's ``default:`` values filled in. The SHA-256 of that section is each artefact's
``config_sha256``.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tdbn.errors import ConfigError
from tdbn.measures.catalogue import SCENARIO_NEEDS

SCHEMA_PATH = Path(__file__).resolve().parents[3] / "workflow" / "schemas" / "config.schema.yaml"


def read_yaml(text: str) -> Any:
    """``yaml.safe_load`` through libyaml's C parser when PyYAML has it (ten times faster
    on the schema; the same safe constructors)."""
    import yaml  # here, not at the top: every stage command imports this module, few read YAML

    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


@functools.lru_cache(maxsize=4)
def load_schema(schema_path: Path = SCHEMA_PATH) -> dict[str, Any]:
    """The config schema, read once per process (the DAG validates every study cell)."""
    return read_yaml(Path(schema_path).read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=4)
def _validator(schema_path: Path):
    import jsonschema

    return jsonschema.Draft202012Validator(load_schema(schema_path))


def schema_defaults(definition: str, schema_path: Path = SCHEMA_PATH) -> dict[str, Any]:
    """The ``default:`` of each property of ``$defs.<definition>`` in the schema (a fresh copy)."""
    properties = load_schema(Path(schema_path))["$defs"][definition].get("properties", {})
    return {key: copy.deepcopy(spec["default"]) for key, spec in properties.items() if "default" in spec}


def with_defaults(definition: str, values: dict[str, Any]) -> dict[str, Any]:
    """``values`` over the schema's defaults of ``$defs.<definition>``."""
    return {**schema_defaults(definition), **values}


def with_top_defaults(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` over the schema's defaults of its top-level keys (``cmu_url``)."""
    properties = load_schema()["properties"]
    return {**{key: copy.deepcopy(spec["default"]) for key, spec in properties.items() if "default" in spec},
            **config}


def validate_config(config: dict[str, Any], schema_path: Path = SCHEMA_PATH) -> None:
    """Raise :class:`ConfigError` naming the offending key if ``config`` breaks the schema."""
    validator = _validator(Path(schema_path))
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        error = errors[0]
        key = ".".join(str(p) for p in error.absolute_path) or "<top level>"
        raise ConfigError(f"config key {key}: {error.message}")


def load_config(path: str | Path) -> dict[str, Any]:
    """Read and validate a YAML config file."""
    import yaml

    path = Path(path)
    try:
        config = read_yaml(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file ({exc.strerror})") from exc
    if not isinstance(config, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    validate_config(config)
    return with_top_defaults(config)


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value
    return base


def load_config_files(files: Sequence[str | Path]) -> dict[str, Any]:
    """``config.yaml`` and overlays (``files[1:]``) merged as Snakemake merges ``--configfile``
    files (a later file's mappings merged in, its other values replacing), then validated."""
    import yaml

    config = load_config(files[0])
    for overlay in files[1:]:
        try:
            extra = read_yaml(Path(overlay).read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError(f"{overlay}: {exc}") from exc
        _merge(config, extra)
    validate_config(config)
    return config


# The model of an experiment (`model:`): the TDBN, or a baseline (DESIGN.md, "Baselines").
MODELS = ("tdbn", "visible_crbm", "taylor_2layer", "tdbn_ar")
# The models on the TDBN's RBM and CRBM (rbm.h5, hidden.h5; the control clamps the CRBM's
# top layer); the others are Taylor CRBMs on the angles (the control an input of the hidden units).
TDBN_MODELS = ("tdbn", "tdbn_ar")
# The settings groups of a section -> their definition in the schema: the schema's defaults,
# then ``defaults.<group>``, then the experiment's own keys.
SETTINGS_GROUPS = {"rbm": "rbm", "crbm": "crbm", "generate": "generate", "visible_crbm": "taylor_crbm",
                   "crbm2": "taylor_crbm", "visible_autoregressive": "visible_autoregressive"}


def model_of(section: dict[str, Any]) -> str:
    """The section's model (:data:`MODELS`)."""
    return section["model"]


def control_units(section: dict[str, Any]) -> int:
    """The width of the control: ``crbm.hidden`` clamped units for the TDBN's models; for a
    Taylor CRBM its input units, one for the gait ``g``, one per motion for a one-hot."""
    control = section["control"]
    if control["scheme"] == "none":
        return 0
    if model_of(section) in TDBN_MODELS:
        return section["crbm"]["hidden"]
    return 1 if control["scheme"] == "gait" else len(control.get("motions", []))


def merged_group(config: dict[str, Any], spec: dict[str, Any], group: str) -> dict[str, Any]:
    """Settings group ``group`` of an experiment ``spec``: the schema's defaults, ``defaults.<group>``, then its own."""
    return with_defaults(SETTINGS_GROUPS[group], {**config.get("defaults", {}).get(group, {}), **spec.get(group, {})})


def experiment_section(config: dict[str, Any], experiment: str) -> dict[str, Any]:
    """The self-contained settings one experiment's stages run with.

    The schema's defaults are overlaid by ``defaults.<part>``, then by
    ``experiments.<name>.<part>`` for the model and generation parts; every scenario
    and the experiment's own keys (``model``, ``root``) start from the schema's defaults
    too; an experiment's own ``seed`` replaces the global one.
    """
    if experiment not in config["experiments"]:
        known = ", ".join(sorted(config["experiments"]))
        raise ConfigError(f"config key experiments.{experiment}: no such experiment (known: {known})")
    spec = copy.deepcopy(config["experiments"][experiment])
    section: dict[str, Any] = {
        "experiment": experiment,
        "seed": spec.pop("seed", config["seed"]),
        "fps": config["fps"],
        "clips": spec.pop("clips"),
        "control": spec.pop("control"),
        "scenarios": {name: with_defaults("scenario", scenario) for name, scenario in spec.pop("scenarios", {}).items()},
    }
    for part in SETTINGS_GROUPS:
        section[part] = merged_group(config, spec, part)
        spec.pop(part, None)
    if "fill_in" in spec:
        section["fill_in"] = with_defaults("fill_in", spec.pop("fill_in"))
    section.update(with_defaults("experiment", spec))
    return section


def section_argument(text: str) -> dict[str, Any]:
    """argparse type of ``--section``: an experiment's section as a JSON object."""
    import argparse

    try:
        section = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(f"--section is not JSON: {exc}") from exc
    if not isinstance(section, dict):
        raise argparse.ArgumentTypeError("--section must be a JSON object")
    return section


# --------------------------------------------------------------------------- can it run?

# The frame rate of the CMU AMC files; the model keeps every (SOURCE_FPS / fps)-th frame.
SOURCE_FPS = 120.0
# Fewer CRBM training windows than this (2.5 s at 40 fps, about two gait cycles) train,
# but the stage warns in its log: a model that has seen so little motion says little.
MIN_TRAINING_WINDOWS = 100
# The largest array set a setting may ask for (a typo such as hidden_per_part 1000
# would otherwise take the machine): the CRBM's autoregressive weights with their
# momentum and update buffers, or one scenario's generated hidden states and angles.
MAX_ARRAY_BYTES = 1 << 30
N_ANGLES = 56  # joint angles of a CMU skeleton (for the size estimate)


def _show(value: Any) -> str:
    return json.dumps(value) if isinstance(value, (str, list, dict)) or value is None else f"{value!r}"


def setting_error(section: dict[str, Any], key: str, value: Any, why: str) -> ConfigError:
    """The one-line error of a setting that cannot run: ``experiment <e>: <key> = <value>: <why>``."""
    return ConfigError(f"experiment {section['experiment']}: {key} = {_show(value)}: {why}")


def amc_frame_count(path: str | Path) -> int:
    """Frames of an AMC file: its frame-number lines (a cheap count; the reader checks the rest)."""
    stat = Path(path).stat()
    return _frame_count(str(Path(path).resolve()), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=64)
def _frame_count(path: str, mtime_ns: int, size: int) -> int:  # the file's identity keys the cache
    with open(path, "rb") as handle:
        return sum(1 for line in handle if line.strip().isdigit())


@functools.lru_cache(maxsize=64)
def _bvh_rate_and_frames(path: str, mtime_ns: int, size: int) -> tuple[float, int]:  # keyed by the file's identity
    from tdbn.motion.bvh import read_bvh

    motion = read_bvh(path)
    return motion.fps, motion.n_frames


def clip_frames(section: dict[str, Any], index: int, cmu_root: str | Path | None = None) -> int | None:
    """Frames of ``clips[index]`` at the model rate, or None while its length is unknown (no stop, no file)."""
    from tdbn.motion.bvh import BvhError
    from tdbn.motion.dataset import DatasetError, frame_step

    clip = section["clips"][index]
    start, stop = clip["start"], clip["stop"]
    if "bvh" in clip:  # a BVH file gives its own rate; a missing one is made by its rule, or reported then
        path = Path(clip["bvh"])
        if not path.is_file():
            return None
        stat = path.stat()
        try:
            rate, total = _bvh_rate_and_frames(str(path.resolve()), stat.st_mtime_ns, stat.st_size)
        except BvhError as exc:
            raise setting_error(section, f"clips[{index}].bvh", clip["bvh"], str(exc)) from None
        try:
            step = frame_step(rate, section["fps"])
        except DatasetError:
            raise setting_error(section, f"clips[{index}].bvh", clip["bvh"],
                                f"its frame time makes {rate:g} fps, which fps = {section['fps']:g} does not "
                                "divide (the model keeps every n-th frame): give an fps that divides it") from None
        name = clip["bvh"]
    else:
        step = frame_step(SOURCE_FPS, section["fps"])
        total = None
        if cmu_root is not None and (Path(cmu_root) / clip["amc"]).is_file():
            total = amc_frame_count(Path(cmu_root) / clip["amc"])
        name = clip["amc"]
    if total is not None:
        if start >= total:
            raise setting_error(section, f"clips[{index}].start", start,
                                f"{name} has {total} frames: give a start below {total}")
        if stop is not None and stop > total:
            raise setting_error(section, f"clips[{index}].stop", stop,
                                f"{name} has {total} frames: give a stop of at most {total}, or null")
        stop = total if stop is None else stop
    if stop is None:
        return None
    return len(range(start, stop, step))


def _check_clips(section: dict[str, Any], cmu_root) -> dict[str, int | None]:
    from tdbn.motion.dataset import DatasetError, frame_step

    fps = section["fps"]
    try:
        if any("bvh" not in clip for clip in section["clips"]):  # a BVH clip's rate is its file's
            frame_step(SOURCE_FPS, fps)
    except DatasetError:
        divisors = ", ".join(f"{SOURCE_FPS / n:g}" for n in (1, 2, 3, 4, 5, 6))
        raise setting_error(section, "fps", fps, f"the model keeps every n-th frame of the {SOURCE_FPS:g} fps "
                            f"AMC files, so fps must divide {SOURCE_FPS:g}: give one of {divisors}, ...") from None
    order = section["crbm"]["order"]
    frames: dict[str, int | None] = {}
    for i, clip in enumerate(section["clips"]):
        if clip["name"] in frames:
            raise setting_error(section, f"clips[{i}].name", clip["name"], "two clips have this name: rename one")
        if clip["stop"] is not None and clip["stop"] <= clip["start"]:
            raise setting_error(section, f"clips[{i}].stop", clip["stop"],
                                f"not after start = {clip['start']}: give a stop above the start, or null")
        n = clip_frames(section, i, cmu_root)
        if n is not None and n < 2:
            raise setting_error(section, f"clips[{i}].stop", clip["stop"],
                                f"clip {clip['name']} keeps {n} frame at {fps:g} fps from start = "
                                f"{clip['start']}, and a CRBM window needs order + 1 = {order + 1}: "
                                f"widen start..stop")
        if n is not None and n <= order:
            raise setting_error(section, "crbm.order", order,
                                f"clip {clip['name']} has {n} frames at {fps:g} fps, and a CRBM window needs "
                                f"order + 1 frames of one clip: give crbm.order <= {n - 1}, or a longer clip")
        frames[clip["name"]] = n
    return frames


def _check_control(section: dict[str, Any], names: list[str]) -> None:
    control, units = section["control"], section["crbm"]["hidden"]
    scheme = control["scheme"]
    for key in ("levels", "motions"):
        needed = {"levels": "gait", "motions": "one_hot"}[key]
        if key in control and scheme != needed:
            raise setting_error(section, f"control.{key}", control[key],
                                f"used only by control scheme {needed}, not {scheme}: remove it or set "
                                f"control.scheme: {needed}")
    if scheme == "gait":
        levels = control.get("levels", {})
        missing = [n for n in names if n not in levels]
        if missing:
            raise setting_error(section, "control.levels", levels,
                                f"the gait scheme clamps a level per clip: add {', '.join(missing)}")
        unknown = [n for n in levels if n not in names]
        if unknown:
            raise setting_error(section, "control.levels", levels,
                                f"{', '.join(unknown)} is not a clip (clips: {', '.join(names)})")
    if scheme == "one_hot":
        motions = control.get("motions", [])
        missing = [n for n in names if n not in motions]
        unknown = [m for m in motions if m not in names]
        if missing or unknown or len(set(motions)) != len(motions):
            raise setting_error(section, "control.motions", motions,
                                f"list every clip exactly once (clips: {', '.join(names)})")
        if units % len(motions):
            raise setting_error(section, "crbm.hidden", units, f"one_hot splits the control units into "
                                f"{len(motions)} equal blocks: give a multiple of {len(motions)}")


def _check_scenarios(section: dict[str, Any], frames: dict[str, int | None]) -> None:
    names, fps, order = list(frames), section["fps"], section["crbm"]["order"]
    scheme = section["control"]["scheme"]
    for name, spec in section["scenarios"].items():
        key = f"scenarios.{name}"
        starts = [(f"{key}.start", spec.get("start", names[0]))] + [
            (f"{key}.sweep.starts[{i}]", s) for i, s in enumerate(spec.get("sweep", {}).get("starts", []))]
        for start_key, start in starts:
            if start not in frames:
                raise setting_error(section, start_key, start, f"not a clip of the experiment: give one of "
                                    f"{', '.join(names)}")
            known = frames[start]
            first = spec.get("start_frame", 0)
            if known is not None and first + order > known:
                raise setting_error(section, f"{key}.start_frame", first,
                                    f"clip {start} has {known} frames and a run starts from the {order} "
                                    f"(crbm.order) after start_frame: give at most {known - order}")
        if "sweep" in spec and "schedule" in spec:
            raise setting_error(section, f"{key}.schedule", spec["schedule"], "a sweep holds its own levels: "
                                "remove the schedule or the sweep")
        if "sweep" in spec and scheme != "gait":
            raise setting_error(section, f"{key}.sweep", spec["sweep"], f"a sweep of g needs control.scheme: "
                                f"gait, not {scheme}: remove the sweep")
        if "schedule" in spec:
            if scheme == "none":
                raise setting_error(section, f"{key}.schedule", spec["schedule"],
                                    "the experiment has no control (scheme none) to schedule: remove it")
            for i, segment in enumerate(spec["schedule"]):
                seg = f"{key}.schedule[{i}]"
                kinds = [k for k in ("hold", "ramp", "level") if k in segment]
                if len(kinds) != 1:
                    raise setting_error(section, seg, segment, "give exactly one of hold, ramp, level")
                if kinds[0] == "level" and scheme != "gait":
                    raise setting_error(section, f"{seg}.level", segment["level"], f"an explicit level of g "
                                        f"needs control.scheme: gait, not {scheme}: hold a motion instead")
                if kinds[0] != "level" and segment[kinds[0]] not in frames:
                    raise setting_error(section, f"{seg}.{kinds[0]}", segment[kinds[0]],
                                        f"not a clip of the experiment: give one of {', '.join(names)}")
                if int(round(segment["seconds"] * fps)) < 1:
                    raise setting_error(section, f"{seg}.seconds", segment["seconds"],
                                        f"less than one frame at {fps:g} fps: give at least {1 / fps:g}")
            total = sum(int(round(s["seconds"] * fps)) for s in spec["schedule"])
            if "seconds" in spec and int(round(spec["seconds"] * fps)) != total:
                raise setting_error(section, f"{key}.seconds", spec["seconds"],
                                    f"the schedule lasts {total / fps:g} s: remove seconds or make them agree")
            n_frames = total
        elif "seconds" not in spec:
            raise setting_error(section, key, spec, "give seconds (or a schedule) for how long it runs")
        else:
            n_frames = int(round(spec["seconds"] * fps))
            if n_frames < 1:
                raise setting_error(section, f"{key}.seconds", spec["seconds"],
                                    f"less than one frame at {fps:g} fps: give at least {1 / fps:g}")
        if "replay" in spec:
            replay = spec["replay"]
            if replay["from_frame"] >= n_frames:
                raise setting_error(section, f"{key}.replay.from_frame", replay["from_frame"],
                                    f"the scenario has {n_frames} frames: give a smaller from_frame")
            if replay["delay_cycles"] < 0:
                raise setting_error(section, f"{key}.replay.delay_cycles", replay["delay_cycles"],
                                    "a replay repeats the past: give a delay of 0 cycles or more")
            if "sweep" in spec:
                raise setting_error(section, f"{key}.replay", replay, "a replay runs on one schedule, not on a "
                                    "sweep: remove one of them")


# The settings every stage reads from the merged section (defaults overlaid by the experiment).
REQUIRED_SETTINGS = {
    "rbm": ("hidden_per_part", "learning_rate", "momentum", "weight_decay", "batch_size", "epochs", "cd_k"),
    "crbm": ("order", "hidden", "learning_rate", "momentum", "weight_decay", "batch_size", "epochs", "cd_k"),
    "generate": ("mode", "gibbs_iterations"),
}


def _numbers(value: Any, key: str):
    """(key, number) of every float below ``value``, keys as the messages name them."""
    if isinstance(value, dict):
        for name, item in value.items():
            yield from _numbers(item, f"{key}.{name}" if key else str(name))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _numbers(item, f"{key}[{i}]")
    elif isinstance(value, float):
        yield key, value


def _check_settings(section: dict[str, Any]) -> None:
    for part, names in REQUIRED_SETTINGS.items():
        for name in names:
            if name not in section[part]:
                raise setting_error(section, f"{part}.{name}", None, f"not set: give it in "
                                    f"defaults.{part} or experiments.{section['experiment']}.{part}")
    for key, number in _numbers(section, ""):
        if not math.isfinite(number):
            raise setting_error(section, key, number, "not a finite number: give a finite value")
    seed = section["seed"]
    if not isinstance(seed, int) or seed < 0:
        raise setting_error(section, "seed", seed, "seeds are integers >= 0")


def _gb(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB"


def hidden_units_of_parts(rbm: dict[str, Any], parts_present) -> list[int]:
    """The bottom RBM's hidden units of each part of :data:`tdbn.motion.parts.PARTS`, in
    order: none for a part not in ``parts_present`` (names), else ``rbm.hidden_of_part``'s
    count where it names the part, else ``rbm.hidden_per_part``."""
    from tdbn.motion.parts import PARTS

    return [int((rbm.get("hidden_of_part") or {}).get(part, rbm["hidden_per_part"]))
            if part in parts_present else 0 for part in PARTS]


def parts_with_channels(section: dict[str, Any]) -> set[str]:
    """The parts that hold channels under the experiment's ``parts`` layout: those naming a joint
    other than the root, and the root's part when the model learns the root (``root: velocity``)."""
    from tdbn.motion.parts import PARTS, ROOT_JOINT, part_table

    table = part_table(section.get("parts") or "cmu_asf")
    return {PARTS[index] for joint, index in table.items() if joint != ROOT_JOINT or section["root"] != "none"}


def _check_sizes(section: dict[str, Any]) -> None:
    hidden = sum(hidden_units_of_parts(section["rbm"], parts_with_channels(section)))
    order = section["crbm"]["order"]
    crbm_bytes = 3 * 8 * order * hidden * hidden
    if crbm_bytes > MAX_ARRAY_BYTES:
        raise setting_error(section, "rbm.hidden_per_part", section["rbm"]["hidden_per_part"],
                            f"{hidden} hidden units with crbm.order = {order} make the CRBM's autoregressive "
                            f"weights and their updates {_gb(crbm_bytes)}, over {_gb(MAX_ARRAY_BYTES)}: give fewer "
                            f"hidden units per part (or a lower crbm.order)")
    fps = section["fps"]
    for name, spec in section["scenarios"].items():
        if "sweep" in spec:
            key, value = "sweep.levels.num", spec["sweep"]["levels"]["num"]
            runs, n_frames = value * len(spec["sweep"]["starts"]), int(round(spec["seconds"] * fps))
        else:
            key, value = "runs", spec.get("runs", 1)
            runs = value
            n_frames = (sum(int(round(s["seconds"] * fps)) for s in spec["schedule"]) if "schedule" in spec
                        else int(round(spec["seconds"] * fps)))
        generated_bytes = 8 * runs * n_frames * (hidden + N_ANGLES) * (2 if "replay" in spec else 1)
        if generated_bytes > MAX_ARRAY_BYTES:
            raise setting_error(section, f"scenarios.{name}.{key}", value,
                                f"{runs} runs of {n_frames} frames make {_gb(generated_bytes)} of generated motion, "
                                f"over {_gb(MAX_ARRAY_BYTES)}: give fewer runs or seconds")


def _check_analysed(section: dict[str, Any], names: list[str]) -> None:
    for name, spec in section["scenarios"].items():
        needs = SCENARIO_NEEDS.get(name)
        if needs is None:
            continue
        key = f"scenarios.{name}"
        missing = [clip for clip in needs["clips"] if clip not in names]
        if missing:
            raise setting_error(section, key, spec, f"its analysis compares with the clips "
                                f"{', '.join(needs['clips'])}: add clip {', '.join(missing)} or rename the scenario")
        kinds = needs.get("schedule", ())
        schedule = spec.get("schedule", [])
        if len(schedule) < len(kinds) or any(kind not in segment for kind, segment in zip(kinds, schedule)):
            raise setting_error(section, f"{key}.schedule", schedule, f"its analysis reads a schedule that starts "
                                f"with {len(kinds)} segments of kind {', '.join(kinds)}: give them")
        motions = needs.get("motions", ())
        asked = [segment.get("hold", segment.get("ramp")) for segment in schedule]
        in_turn = [m for i, m in enumerate(asked) if i == 0 or m != asked[i - 1]]  # a ramp then a hold: one
        if motions and tuple(in_turn[: len(motions)]) != motions:
            raise setting_error(section, f"{key}.schedule", schedule, f"its analysis reads a schedule whose hold "
                                f"or ramp segments ask for {', '.join(motions)} in turn: give them")
        if spec.get("runs", 1) < needs.get("runs", 1):
            raise setting_error(section, f"{key}.runs", spec.get("runs", 1),
                                f"its analysis compares runs: give at least {needs['runs']}")
        if "seconds" in needs and spec.get("seconds", needs["seconds"]) < needs["seconds"]:
            raise setting_error(section, f"{key}.seconds", spec["seconds"],
                                f"its analysis needs at least {needs['seconds']:g} s")
        for part in ("replay", "sweep"):
            if needs.get(part) and part not in spec:
                raise setting_error(section, key, spec, f"its analysis reads the {part}: give {key}.{part}")
        if needs.get("sweep") and not set(needs["clips"]) <= set(spec["sweep"]["starts"]):
            raise setting_error(section, f"{key}.sweep.starts", spec["sweep"]["starts"],
                                f"its analysis compares runs started from {' and '.join(needs['clips'])}: list both")


def check_section(section: dict[str, Any], cmu_root: str | Path | None = None) -> None:
    """Raise :class:`ConfigError` (one line naming the key) if a schema-valid section cannot run.

    Checked without training: fps divides the AMC rate, each clip's start < stop and
    (when its length is known: a ``stop``, or the AMC file under ``cmu_root``) its
    frames against ``crbm.order``, the clip names the control and the scenarios use,
    the control scheme against the control settings and the control units, each
    scenario's length, start frame and replay, what the analyses read of the
    contract's scenarios, array sizes under :data:`MAX_ARRAY_BYTES`, the seed, every
    hyperparameter set and every number finite. What only training shows
    (a diverging run) the stage reports in the same form.
    """
    _check_settings(section)
    frames = _check_clips(section, cmu_root)
    _check_control(section, list(frames))
    _check_scenarios(section, frames)
    _check_sizes(section)
    _check_analysed(section, list(frames))


def check_config(config: dict[str, Any], cmu_root: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """Every experiment's section, each checked by :func:`check_section`."""
    sections = {}
    for name in config["experiments"]:
        section = experiment_section(config, name)
        check_section(section, cmu_root)
        sections[name] = section
    return sections
