# Settings shared by the rules: the experiments, the CMU root, each experiment's section.

import json
import os
import re
import sys

from tdbn.motion.cmu import file_url, pinned_checksums, resolve_root
from tdbn.measures.catalogue import analyses_for, figure_names
from tdbn.errors import ConfigError
from tdbn.experiments.cells import (
    FILL_FIGURE,
    FILL_TABLE,
    MODEL_FILL_METHODS,
    skeleton_name,
    artefact_owners,
    artefact_path,
    cell_record,
    model_of,
    stage_keys,
)
from tdbn.experiments.config import TDBN_MODELS, check_config, check_section, with_top_defaults
from tdbn.experiments.studies import all_sections, check_unique_variants
from tdbn.hashing import canonical_json

EXPERIMENTS = list(config["experiments"])

# `--config cmu_root=...` beats TDBN_CMU_ROOT, which beats config.yaml.
CMU_ROOT = str(
    resolve_root(config["cmu_root"], workflow.config_settings.config.get("cmu_root"))
)
CMU_URL = with_top_defaults(config)["cmu_url"]

# Every section the DAG builds: the experiments and every cell (variant x seed x
# experiment) of every study. Well-typed but impossible settings, and a bad study, stop the DAG here before
# any rule runs, in one line naming the experiment (or study, variant) and the key.
try:
    check_config(config, CMU_ROOT)
    check_unique_variants(workflow.configfiles)
    SECTIONS = all_sections(config)
    for _cell, _section in SECTIONS.items():
        if _cell.startswith("studies/"):
            check_section(_section, CMU_ROOT)
except ConfigError as exc:
    sys.exit(f"error: {exc}")
STUDIES = list(config.get("studies") or {})

# The SHA-256 of the settings that make each artefact of each cell (`stage_keys`): the
# stages' rerun triggers (`settings_of`) and the sharing of artefacts between cells.
STAGE_KEYS = {cell: stage_keys(section) for cell, section in SECTIONS.items()}

# No work done twice: each artefact is built once, under the first cell (in the order of
# SECTIONS: experiments, then study cells) whose settings make it.
OWNERS = artefact_owners(SECTIONS, STAGE_KEYS)


wildcard_constraints:
    experiment="|".join(re.escape(name) for name in SECTIONS),


def artefact(cell, name):
    """Where the artefact ``name`` (``data.h5``, ``generated/<s>.h5``, ``metrics``) of ``cell`` is built."""
    return artefact_path(OWNERS, cell, name)


def study_cells(study):
    return [cell for cell in SECTIONS if cell.startswith(f"studies/{study}/")]


# What a study makes besides its cells' artefacts (workflow/rules/studies.smk).
STUDY_OUTPUTS = ["claims.csv", "summary.csv", "best.csv", "fill.csv", "claims.png"]


def study_targets(study):
    """A study's tables (the fill-in of each cell that fills in, with its own models, among
    them) and figure, and every cell's cell.json."""
    return [f"results/studies/{study}/{name}" for name in STUDY_OUTPUTS] + [
        f"results/{cell}/cell.json" for cell in study_cells(study)
    ]


def study_config_json(wildcards):
    # in the config's own order (not canonical_json's sorted keys): the order of the
    # studies decides which cell owns a shared artefact, as in SECTIONS
    return json.dumps(config, separators=(",", ":"))


def artefact_of(name):
    """Input function: the owner's path of artefact ``name`` of the rule's experiment."""
    return lambda wildcards: artefact(wildcards.experiment, name)


def is_tdbn(wildcards):
    """The TDBN or the TDBN with a visible autoregressive term: a model on rbm.h5 and hidden.h5."""
    return model_of(SECTIONS[wildcards.experiment]) in TDBN_MODELS


def tdbn_inputs(wildcards, names):
    """The RBM artefacts a TDBN stage reads; a Taylor CRBM has none."""
    if not is_tdbn(wildcards):
        return {}
    return {name: artefact(wildcards.experiment, f"{name}.h5") for name in names}


def model_inputs(wildcards, names_of_model):
    """The artefacts only some models' stage reads: ``names_of_model`` maps a model to their names."""
    names = names_of_model.get(model_of(SECTIONS[wildcards.experiment]), [])
    return {name: artefact(wildcards.experiment, f"{name}.h5") for name in names}


def input_flags(input, names):
    """``--<name> <path>`` for each of ``names`` the rule's input has."""
    return " ".join(f"--{name} '{input[name]}'" for name in names if name in input.keys())

# Every CMU file any experiment reads, with its pinned SHA-256.
CHECKSUMS = {}
for _section in SECTIONS.values():
    CHECKSUMS.update(pinned_checksums(_section["clips"]))


def section_json(wildcards):
    """The experiment's settings, as one JSON argument of the stage command (any change reruns the job)."""
    return canonical_json(SECTIONS[wildcards.experiment])


def settings_of(name):
    """Params: the SHA-256 of the settings that make artefact ``name`` (``{scenario}`` filled
    in), the stage's rerun trigger: editing a scenario regenerates that scenario, not the models."""
    return lambda wildcards: STAGE_KEYS[wildcards.experiment][name.format(**wildcards)]


def stage_section_json(wildcards, input):
    """The whole section for a stage whose settings `settings_of` tracks. A function of
    ``input``: Snakemake's params trigger skips such params, so only the settings that make
    the artefact (the `settings` param beside it) decide a rerun, not the rest of the section."""
    return section_json(wildcards)


def cmu_file(relative):
    return os.path.join(CMU_ROOT, relative)


def clip_files(wildcards):
    files, made = [], []
    for clip in SECTIONS[wildcards.experiment]["clips"]:
        if "bvh" in clip:  # a BVH file (and its provenance) may be made by a rule (workflow/rules/bvh.smk)
            made.extend(clip[key] for key in ("bvh", "provenance") if key in clip and clip[key] not in made)
            continue
        for relative in (clip["asf"], clip["amc"]):
            if cmu_file(relative) not in files:
                files.append(cmu_file(relative))
    # ancient(): a copy of the database is never newer-than-results, whatever its mtime.
    return [ancient(f) for f in files] + made


def generated_of(cell):
    return [artefact(cell, f"generated/{scenario}.h5") for scenario in SECTIONS[cell]["scenarios"]]


def generated_files(wildcards):
    return generated_of(wildcards.experiment)


def is_bvh(cell):
    """Whether the cell learns from BVH files (its skeleton and exports are BVH, no AMC)."""
    return "bvh" in SECTIONS[cell]["clips"][0]


def cells_regex(bvh):
    """Wildcard constraint: the cells that learn from BVH files (``bvh``), or from ASF/AMC."""
    return "|".join(re.escape(cell) for cell in SECTIONS if is_bvh(cell) == bvh) or "^$"


def skeleton_path(cell):
    """The skeleton the preprocess stage wrote beside the cell's (shared) data.h5: the first
    clip's ASF copied (``skeleton.asf``), or its BVH file's hierarchy (``skeleton.bvh``)."""
    return os.path.join(os.path.dirname(artefact(cell, "data.h5")), skeleton_name(SECTIONS[cell]))


def skeleton_file(wildcards):
    return skeleton_path(wildcards.experiment)


def cell_outputs(cell):
    """What the default DAG makes in a default experiment's own folder besides the stage
    artefacts, by name under it: the figures its scenarios make (the periodic amplitudes'
    where it has a scenario of the fidelity analysis), an animation and the exports of
    every scenario: AMC (with its ASF) and BVH, or BVH alone for an experiment learnt from
    BVH files (export_motion_bvh); none for a study cell."""
    if cell not in EXPERIMENTS:
        return []
    scenarios = SECTIONS[cell]["scenarios"]
    amplitude = ["figures/periodic_amplitude.png"] if "fidelity" in analyses_for(scenarios) else []
    suffixes = ("bvh",) if is_bvh(cell) else ("amc", "asf", "bvh")
    return (
        [f"figures/{figure}.png" for figure in figure_names(scenarios)]
        + amplitude
        + [f"animations/{scenario}.gif" for scenario in scenarios]
        + [f"export/{scenario}.{suffix}" for scenario in scenarios for suffix in suffixes]
    )



# Snakemake (9.27) re-runs its scheduler from a rate-limit timer that every pass starts anew,
# so the passes multiply with the jobs finished: 5,357 passes and 10-11 CPU-s of its own for
# the 135 jobs of the default DAG here, 29 CPU-s for a 239-job study (snakemake/snakemake#3744).
# The timer fires every `timespan` seconds; spacing it SCHEDULER_TIMER_SECONDS apart at the
# same rate (100 jobs per 1 s becomes 1000 per 10 s) cuts those to 5.5 and 10 CPU-s. Done
# from the Snakefile's onstart rather than in a workflow profile, which Snakemake announces on
# stderr at every run (and an error is one line). The timers still pending at the end are
# cancelled by its onsuccess/onerror, or Snakemake would wait for them before exiting.
SCHEDULER_TIMER_SECONDS = 10


def space_scheduler_timers(scheduling_settings, seconds=SCHEDULER_TIMER_SECONDS):
    """Stretch Snakemake's job-rate window to ``seconds`` at the same jobs per second.

    Called at ``onstart``, once the scheduler exists: its rate limiter reads this very
    window object at every pass.
    """
    from snakemake.logging import logger

    limit = getattr(scheduling_settings, "max_jobs_per_timespan", None)
    if limit is None or not 0 < getattr(limit, "timespan", seconds) < seconds:
        return
    limit.max_jobs = max(1, round(limit.max_jobs * seconds / limit.timespan))
    limit.timespan = seconds
    logger.debug(f"scheduler rate-limit window: {limit.max_jobs} jobs per {limit.timespan} s")


def cancel_scheduler_timers():
    """Cancel the scheduler's pending rate-limit timers, so that Snakemake exits at once."""
    import threading

    for thread in threading.enumerate():
        if isinstance(thread, threading.Timer):
            thread.cancel()

