"""The configuration: loading, schema validation and per-experiment sections.

Snakemake validates ``config.yaml`` itself at start-up (``snakemake.utils.validate``);
this module gives the library and the tests the same checks without Snakemake, and
builds the *section* of one experiment that a stage is run with: the global keys
(``seed``, ``fps``, ``cmu_url``) and the experiment's keys with the shared
``defaults`` filled in. The SHA-256 of that section is each artefact's
``config_sha256``.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import jsonschema
import yaml

SCHEMA_PATH = Path(__file__).resolve().parents[3] / "workflow" / "schemas" / "config.schema.yaml"


class ConfigError(ValueError):
    """A configuration that does not match the schema; the message names the key."""


def validate_config(config: dict[str, Any], schema_path: Path = SCHEMA_PATH) -> None:
    """Raise :class:`ConfigError` naming the offending key if ``config`` breaks the schema."""
    schema = yaml.safe_load(Path(schema_path).read_text(encoding="utf-8"))
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        error = errors[0]
        key = ".".join(str(p) for p in error.absolute_path) or "<top level>"
        raise ConfigError(f"config key {key}: {error.message}")


def load_config(path: str | Path) -> dict[str, Any]:
    """Read and validate a YAML config file."""
    path = Path(path)
    try:
        config = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(config, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    validate_config(config)
    return config


def experiment_section(config: dict[str, Any], experiment: str) -> dict[str, Any]:
    """The self-contained settings one experiment's stages run with.

    ``defaults.<part>`` are overlaid by ``experiments.<name>.<part>`` for the model and
    generation parts; an experiment's own ``seed`` replaces the global one.
    """
    if experiment not in config["experiments"]:
        known = ", ".join(sorted(config["experiments"]))
        raise ConfigError(f"config key experiments.{experiment}: no such experiment (known: {known})")
    spec = copy.deepcopy(config["experiments"][experiment])
    defaults = config.get("defaults", {})
    section: dict[str, Any] = {
        "experiment": experiment,
        "seed": spec.pop("seed", config["seed"]),
        "fps": config["fps"],
        "clips": spec.pop("clips"),
        "control": spec.pop("control"),
        "scenarios": spec.pop("scenarios", {}),
    }
    for part in ("rbm", "crbm", "generate"):
        section[part] = {**defaults.get(part, {}), **spec.pop(part, {})}
    section.update(spec)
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


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no spaces: the same settings always give the same text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


def config_sha256(section: dict[str, Any]) -> str:
    return hashlib.sha256(canonical_json(section).encode("utf-8")).hexdigest()


# The scenarios a control-unit sweep variant generates: what its table reports.
SWEEP_SCENARIOS = ("walk_held", "run_held", "walk_to_run", "run_to_walk", "ramp_up", "ramp_down")


def control_unit_variants(section: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The experiment re-run with each size of the 2nd hidden layer in ``sweeps.control_units``.

    Each variant is a full section named ``<experiment>_units<K>`` with ``crbm.hidden = K``
    and only the switch and ramp scenarios, so the sweep's table can compare transition
    time and hysteresis width across K.
    """
    variants = {}
    for units in section.get("sweeps", {}).get("control_units", []):
        variant = copy.deepcopy(section)
        variant.pop("sweeps")
        variant["experiment"] = f"{section['experiment']}_units{units}"
        variant["crbm"]["hidden"] = units
        variant["scenarios"] = {k: v for k, v in section["scenarios"].items() if k in SWEEP_SCENARIOS}
        variants[variant["experiment"]] = variant
    return variants
