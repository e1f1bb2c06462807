# Settings shared by the rules: the experiments, the CMU root, each experiment's section.

import json
import os
import sys

from tdbn.motion.cmu import file_url, pinned_checksums, resolve_root
from tdbn.render.figures import figure_names
from tdbn.experiments.config import (
    ConfigError,
    canonical_json,
    check_config,
    control_unit_variants,
    experiment_section,
)

EXPERIMENTS = list(config["experiments"])

# `--config cmu_root=...` beats TDBN_CMU_ROOT, which beats config.yaml.
CMU_ROOT = str(
    resolve_root(config["cmu_root"], workflow.config_settings.config.get("cmu_root"))
)
CMU_URL = config.get("cmu_url", "http://mocap.cs.cmu.edu")

# Well-typed but impossible settings stop the DAG before any rule runs, in one line.
try:
    check_config(config, CMU_ROOT)
except ConfigError as _error:
    sys.exit(f"error: {_error}")

SECTIONS = {name: experiment_section(config, name) for name in EXPERIMENTS}

# Ablations: each experiment's `sweeps.control_units` become experiments of their own.
UNIT_VARIANTS = {name: control_unit_variants(SECTIONS[name]) for name in EXPERIMENTS}
for _variants in UNIT_VARIANTS.values():
    SECTIONS.update(_variants)
SWEPT = [name for name in EXPERIMENTS if UNIT_VARIANTS[name]]

# Every CMU file any experiment reads, with its pinned SHA-256.
CHECKSUMS = {}
for _section in SECTIONS.values():
    CHECKSUMS.update(pinned_checksums(_section["clips"]))


def section_json(wildcards):
    """The experiment's settings, as one JSON argument of the stage command."""
    return canonical_json(SECTIONS[wildcards.experiment])


def cmu_file(relative):
    return os.path.join(CMU_ROOT, relative)


def clip_files(wildcards):
    files = []
    for clip in SECTIONS[wildcards.experiment]["clips"]:
        for relative in (clip["asf"], clip["amc"]):
            if cmu_file(relative) not in files:
                files.append(cmu_file(relative))
    # ancient(): a copy of the database is never newer-than-results, whatever its mtime.
    return [ancient(f) for f in files]


def generated_files(wildcards):
    return [
        f"results/{wildcards.experiment}/generated/{scenario}.h5"
        for scenario in SECTIONS[wildcards.experiment]["scenarios"]
    ]


def skeleton_file(wildcards):
    """The copy of the first clip's ASF the preprocess stage wrote: the skeleton motion is drawn on."""
    return f"results/{wildcards.experiment}/skeleton.asf"


def scenario_outputs(pattern):
    """``pattern`` (with {experiment} and {scenario}) for every scenario of every experiment."""
    return [
        pattern.format(experiment=experiment, scenario=scenario)
        for experiment in EXPERIMENTS
        for scenario in SECTIONS[experiment]["scenarios"]
    ]


def unit_variant_metrics(wildcards):
    return [f"results/{variant}/metrics" for variant in UNIT_VARIANTS[wildcards.experiment]]


def figure_outputs():
    """Every figure of every experiment: those its scenarios make."""
    return [
        f"results/{experiment}/figures/{figure}.png"
        for experiment in EXPERIMENTS
        for figure in figure_names(SECTIONS[experiment]["scenarios"])
    ]
