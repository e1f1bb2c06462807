"""Where each artefact of a cell lives: the stage keys, the owners and a study's manifest.

A *cell* is one section the DAG builds: an experiment of the config
(``results/<experiment>/``) or a study cell (``results/studies/<study>/<variant>/seed<N>/
<experiment>/``, :mod:`tdbn.experiments.studies`). No work is done twice:
:func:`stage_keys` gives the SHA-256 of exactly the settings that make each artefact of
a section, and every cell with the same key for an artefact uses one file, built under
the first cell that has it (:func:`artefact_owners`): the default experiments come
first, so the ``shipped`` variant at the config's seed *is* the default DAG's
experiment, and ``data.h5`` is shared across seeds.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tdbn.experiments.config import TDBN_MODELS, control_units, model_of, schema_defaults
from tdbn.experiments.studies import RESERVED, SHIPPED, all_sections
from tdbn.hashing import config_sha256


def _sha(value: Any) -> str:
    return config_sha256({"value": value})


# Keys of an experiment's section that no setting of data.h5 depends on (the control's
# width, control_units, is added back): the later stages' settings, the seed and the labels.
LATER_STAGE_KEYS = frozenset({"cell", "experiment", "seed", "model", "rbm", "crbm", "generate", "scenarios",
                              "fill_in", "visible_crbm", "crbm2", "visible_autoregressive"})

# The fill-in methods that run the trained model, each the model it runs (the others read
# only data.h5's frames).
MODEL_FILL_METHODS = {"tdbn": "tdbn", "visible_crbm": "visible_crbm"}
# What of ``fill_in`` makes one filled file: the motion, where the gap starts, and (for a
# model's method) how the model alternates.
FILL_MOTION_KEYS = ("asf", "amc", "sha256", "asf_sha256", "from_frame")
FILL_MODEL_KEYS = ("iterations", "mode", "chains", "observed", "missing_state")


#: The RBM settings that came after the thesis's, each with the schema default that changes nothing,
#: and the settings that mean nothing without it (``sparsity_target`` without ``sparsity_cost``).
NEUTRAL_RBM_KEYS = {"persistent": (), "sparsity_cost": ("sparsity_target",), "balance_clips": ()}


def rbm_key_settings(rbm: dict[str, Any]) -> dict[str, Any]:
    """The RBM's settings as its key sees them: a key of :data:`NEUTRAL_RBM_KEYS` at its schema
    default is left out, as if absent, so that the artefacts built before it existed keep their
    key and a variant may pin the thesis's training without splitting its artefacts."""
    defaults = schema_defaults("rbm")
    rbm = dict(rbm)
    for key, dependents in NEUTRAL_RBM_KEYS.items():
        if rbm.get(key, defaults[key]) == defaults[key]:
            for name in (key, *dependents):
                rbm.pop(name, None)
    return rbm


def stage_keys(section: dict[str, Any]) -> dict[str, str]:
    """SHA-256 of the settings that make each artefact of ``section``.

    Keys ``data.h5``, ``rbm.h5``, ``hidden.h5`` (the TDBN's models only), ``crbm.h5``,
    ``crbm2.h5`` (``taylor_2layer`` only), ``generated/<scenario>.h5`` and ``metrics``; with ``fill_in``, ``fill/<part>/<method>.h5``
    of each part and method and ``fill/metrics.csv`` (the table and its figure,
    :data:`FILL_FIGURE`). Two sections with the same key for
    an artefact make the same bytes (apart from provenance), so they share one file.
    The experiment's name, the study labels and unrelated scenarios are not part of it.
    """
    model, seed = model_of(section), section["seed"]
    # data.h5 depends on every setting but those of the later stages and the labels: a new
    # key of the experiment (e.g. `root`) then splits the data rather than sharing it wrongly
    data_settings = {key: value for key, value in section.items() if key not in LATER_STAGE_KEYS}
    keys = {"data.h5": _sha(["data", data_settings, control_units(section)])}
    if model in TDBN_MODELS:
        # the RBM sees the angles alone, not the control columns (crbm.hidden wide)
        frames = _sha(["frames", {key: value for key, value in data_settings.items() if key != "control"}])
        keys["rbm.h5"] = _sha(["rbm", frames, rbm_key_settings(section["rbm"]), seed])
        keys["hidden.h5"] = _sha(["hidden", keys["rbm.h5"]])
        below = _sha([keys["data.h5"], keys["hidden.h5"]])
    else:
        below = keys["data.h5"]
    # a null setting is the schema's default, its absence: a new optional setting splits no artefact
    crbm = {key: value for key, value in section["crbm"].items() if value is not None}
    model_settings = {"tdbn": [crbm], "tdbn_ar": [crbm, section["visible_autoregressive"]]}.get(
        model, [section["visible_crbm"]])
    keys["crbm.h5"] = _sha(["crbm", model, below, *model_settings, seed])
    if model == "taylor_2layer":
        keys["crbm2.h5"] = _sha(["crbm2", keys["crbm.h5"], section["crbm2"], seed])
    generated = []
    for scenario in sorted(section["scenarios"]):
        key = _sha(["generated", keys.get("crbm2.h5", keys["crbm.h5"]), keys.get("rbm.h5"), scenario,
                    section["scenarios"][scenario], section["generate"], seed])
        keys[f"generated/{scenario}.h5"] = key
        generated.append(key)
    keys["metrics"] = _sha(["metrics", keys["data.h5"], generated])
    if "fill_in" in section:
        keys.update(fill_keys(section["fill_in"], keys, model))
    return keys


# The skeleton the preprocess stage writes beside data.h5 (the workflow names the same file):
# the first clip's ASF copied, or the hierarchy of its BVH file.
SKELETON = "skeleton.asf"
BVH_SKELETON = "skeleton.bvh"


def skeleton_name(section: dict[str, Any]) -> str:
    """:data:`SKELETON`, or :data:`BVH_SKELETON` for a section whose clips are BVH files."""
    return BVH_SKELETON if "bvh" in section["clips"][0] else SKELETON
FILL_TABLE = "fill/metrics.csv"
FILL_FIGURE = "fill/right_hip.png"  # the right hip (rfemur) of the right leg filled in, as Taylor et al. draw it


def fill_keys(spec: dict[str, Any], keys: dict[str, str], model: str) -> dict[str, str]:
    """The keys of the fill-in artefacts of a ``fill_in`` spec, given the section's other
    ``keys`` and its ``model``: a model's method only where the cell has that model."""
    motion = {key: spec.get(key) for key in FILL_MOTION_KEYS}
    alternation = {key: spec[key] for key in FILL_MODEL_KEYS}
    filled = {}
    for part in spec["parts"]:
        for method in spec["methods"]:
            if MODEL_FILL_METHODS.get(method, model) != model:
                continue
            made_by = [keys["crbm.h5"], alternation] if method in MODEL_FILL_METHODS else []
            filled[f"fill/{part}/{method}.h5"] = _sha(["fill", method, part, motion, keys["data.h5"], *made_by])
    table = _sha(["fill table", keys["data.h5"], [filled[name] for name in sorted(filled)]])
    return {**filled, FILL_TABLE: table, FILL_FIGURE: table}


def artefact_owners(sections: dict[str, dict[str, Any]],
                    keys: dict[str, dict[str, str]] | None = None) -> dict[str, dict[str, str]]:
    """cell -> artefact -> the cell whose ``results/<cell>/<artefact>`` is built (first with that key);
    ``keys`` the cells' :func:`stage_keys` if already computed."""
    first: dict[str, str] = {}
    owners: dict[str, dict[str, str]] = {}
    for cell, section in sections.items():
        owners[cell] = {}
        for artefact, key in (stage_keys(section) if keys is None else keys[cell]).items():
            owners[cell][artefact] = first.setdefault(f"{artefact}:{key}", cell)
    return owners


def artefact_path(owners: dict[str, dict[str, str]], cell: str, name: str) -> str:
    """Where artefact ``name`` (``data.h5``, ``generated/<s>.h5``, ``metrics``) of ``cell`` is built."""
    return f"results/{owners[cell][name]}/{name}"


# The artefacts that hold a model's parameters (what `parameters` counts).
MODEL_FILES = ("rbm.h5", "crbm.h5", "crbm2.h5")
TRAINING_STAGES = {"rbm.h5": "train_rbm", "hidden.h5": "encode", "crbm.h5": "train_crbm", "crbm2.h5": "train_crbm2"}


def study_manifest(config: dict[str, Any], study: str, root: str = ".") -> list[dict[str, Any]]:
    """The cells of ``study`` with where their summary, fill-in table, training and generation
    benchmarks are."""
    sections = all_sections(config)
    owners = artefact_owners(sections)
    keys = [k for overrides in (config["studies"][study].get("variants") or {}).values()
            for k in (overrides or {}) if k != RESERVED]
    cells = []
    for cell, section in sections.items():
        if not cell.startswith(f"studies/{study}/"):
            continue

        def benchmark(name, stage):
            return Path(root, "results", "benchmarks", owners[cell][name], stage + ".tsv")

        cells.append({
            "study": study, "variant": section["cell"]["variant"], "seed": section["seed"],
            "experiment": section["experiment"],
            "summary": Path(root, artefact_path(owners, cell, "metrics"), "summary.csv"),
            "train_benchmarks": [benchmark(n, s) for n, s in TRAINING_STAGES.items() if n in owners[cell]],
            "model_files": [Path(root, artefact_path(owners, cell, name)) for name in MODEL_FILES if name in owners[cell]],
            "generate_benchmarks": [(benchmark(f"generated/{s}.h5", f"generate_{s}"),
                                     Path(root, artefact_path(owners, cell, f"generated/{s}.h5")))
                                    for s in section["scenarios"]],
            "settings": {key: dotted_value(section, key) for key in keys},
            # the fill-in table of a cell whose experiment fills in (None: it does not)
            "fill": Path(root, artefact_path(owners, cell, FILL_TABLE)) if FILL_TABLE in owners[cell] else None,
        })
    return cells


def dotted_value(section: dict[str, Any], key: str) -> Any:
    """The value at a dotted path of a section (None where it is not set)."""
    value: Any = section
    for part in key.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def cell_record(cell: str, section: dict[str, Any], owners: dict[str, dict[str, str]],
                outputs: Iterable[str] = ()) -> dict[str, Any]:
    """The ``cell.json`` of ``cell`` (its fields: :mod:`tdbn.artifacts`): what the cell is and,
    for each of its artefacts, the path relative to the project root where it is built.

    A default experiment (``results/<experiment>/``) is the variant ``shipped`` of no
    study (``study`` null) at the config's seed. ``outputs``: more files the DAG writes
    into the cell's own folder (figures, animations, exports), by name under it.
    """
    labels = section.get("cell") or {}
    artefacts: dict[str, str] = {}
    for name in owners[cell]:
        path = artefact_path(owners, cell, name)
        artefacts[name] = path
        if name == "data.h5":  # the preprocess stage writes the skeleton beside it
            artefacts[skeleton_name(section)] = f"{path.rsplit('/', 1)[0]}/{skeleton_name(section)}"
        if name == "metrics":
            artefacts["metrics/summary.csv"] = f"{path}/summary.csv"
    artefacts.update({name: f"results/{cell}/{name}" for name in outputs})
    return {"study": labels.get("study"), "variant": labels.get("variant", SHIPPED), "seed": section["seed"],
            "experiment": section["experiment"], "overrides": labels.get("overrides", {}),
            "folder": f"results/{cell}", "artefacts": artefacts}


def _stored_key(path: Path) -> str | None:
    import h5py

    with h5py.File(path, "r") as handle:
        value = handle.attrs.get("settings_sha256")
    return value.decode() if isinstance(value, bytes) else value


def _reads(name: str, artefacts: Iterable[str]) -> list[str]:
    """The HDF5 artefacts of a cell that its output ``name``, one that stores no stage key,
    is computed from: a filled file from the model (or data.h5 alone, for a method that
    runs none), the metrics from every model and generated file, the fill-in table and its
    figure from the filled files."""
    if name.startswith("fill/") and name.endswith(".h5"):
        method = name.rsplit("/", 1)[1].removesuffix(".h5")
        return ["data.h5", *(a for a in MODEL_FILES + ("hidden.h5",) if method in MODEL_FILL_METHODS and a in artefacts)]
    if name == "metrics":
        return [a for a in artefacts if a.endswith(".h5") and not a.startswith("fill/")]
    return [a for a in artefacts if a == "data.h5" or a.startswith("fill/") and a.endswith(".h5")]


def _unstamped(artefacts: Iterable[str]) -> list[str]:
    """The outputs that store no stage key, each after the ones it reads: the filled files
    (the fill command also runs outside the DAG), the metrics folder, the fill-in table."""
    names = list(artefacts)
    return ([a for a in names if a.startswith("fill/") and a.endswith(".h5")]
            + [a for a in names if a in ("metrics", FILL_TABLE, FILL_FIGURE)])


def stale_artefacts(sections: dict[str, dict[str, Any]], root: str | Path = ".") -> dict[Path, str]:
    """Result files built with other settings than ``sections`` (:func:`all_sections`) ask
    for: path -> why.

    A stage's HDF5 artefact is stale when the ``settings_sha256`` it stores is not its
    stage key now. The outputs that store no key (:func:`_unstamped`) are stale when a file
    they are computed from is stale or not built yet. Snakemake's own rerun triggers miss
    these when its metadata is absent (results copied from another checkout) or when run
    with ``--rerun-triggers mtime``; a change of the fill-in settings alone, which no filled
    file records, is left to Snakemake's params trigger.
    """
    keys = {cell: stage_keys(section) for cell, section in sections.items()}
    owners = artefact_owners(sections, keys)
    stale: dict[Path, str] = {}
    for cell, artefacts in owners.items():
        unstamped = set(_unstamped(artefacts))
        for name, owner in artefacts.items():
            path = Path(root, "results", owner, name)
            if owner == cell and name.endswith(".h5") and name not in unstamped and path.exists():
                stored = _stored_key(path)
                if stored != keys[cell][name]:
                    stale[path] = "built with other settings" if stored else "stores no settings_sha256"
    for cell, artefacts in owners.items():
        for name in _unstamped(artefacts):
            path = Path(root, "results", artefacts[name], name)
            if not path.exists() or path in stale:
                continue
            sources = [Path(root, "results", artefacts[source], source) for source in _reads(name, artefacts)]
            # a stale source is named before one not built yet: it is the change that made this stale
            changed = [source for source in sources if source in stale]
            missing = [source for source in sources if not source.exists()]
            if changed or missing:
                stale[path] = f"reads {changed[0]}, stale" if changed else f"reads {missing[0]}, not built"
    return stale
