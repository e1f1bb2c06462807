"""A trained model read back from its artefacts: the one loader the stages, the player and tools use.

``rbm.h5`` and ``crbm.h5`` hold the fitted parameters (schema in :mod:`tdbn.artifacts`);
the estimators are rebuilt from them with ``from_arrays``, fitted and ready to transform
or to drive a :class:`tdbn.models.generator.Generator`. :func:`load_experiment` reads a
whole trained experiment folder, skeleton included (the ASF copy the preprocess stage
wrote and ``data.h5`` names), so no reader of results needs the CMU files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tdbn import artifacts
from tdbn.models.crbm import ConditionalRBM
from tdbn.models.rbm import GaussianBernoulliRBM


def load_rbm(path: str | Path) -> GaussianBernoulliRBM:
    """The bottom RBM of ``rbm.h5``."""
    a = artifacts.read_artifact(path, "rbm")
    return GaussianBernoulliRBM.from_arrays(a["weights"], a["visible_bias"], a["hidden_bias"], a["mask"])


def load_crbm(path: str | Path) -> ConditionalRBM:
    """The CRBM of ``crbm.h5``."""
    a = artifacts.read_artifact(path, "crbm")
    return ConditionalRBM.from_arrays(a["autoregressive"], a["weights"], a["visible_bias"], a["hidden_bias"])


@dataclass
class TrainedExperiment:
    """A trained experiment's folder ``results/<experiment>/`` read back: data, model and skeleton.

    ``root_pose`` is the held root the preprocess stage recorded over the training frames.
    """

    folder: Path
    data: artifacts.Artifact
    hidden: np.ndarray  # (T, H) p(h = 1 | v) of every training frame
    rbm: GaussianBernoulliRBM
    crbm: ConditionalRBM
    skeleton: Any  # tdbn.motion.acclaim.Skeleton
    skeleton_path: Path
    root_pose: Any  # tdbn.motion.export.RootPose

    @property
    def paths(self) -> dict[str, Path]:
        return experiment_paths(self.folder)


def experiment_paths(folder: str | Path) -> dict[str, Path]:
    """The artefacts of a trained experiment: ``data``, ``hidden``, ``rbm``, ``crbm`` -> their paths."""
    return {name: Path(folder) / f"{name}.h5" for name in ("data", "hidden", "rbm", "crbm")}


def _rerun_preprocess(data: artifacts.Artifact) -> str:
    return f"rerun its preprocess stage: snakemake --cores 2 --forcerun preprocess {data.path}"


def skeleton_path(data: artifacts.Artifact) -> Path:
    """The ASF copy ``data.h5`` names (attribute ``skeleton``), checked against its recorded SHA-256."""
    name = data.attrs.get("skeleton")
    if not name:
        raise artifacts.ArtifactError(f"{data.path}: names no skeleton (made by an older pipeline); "
                                      + _rerun_preprocess(data))
    path = Path(data.path).parent / str(name)
    if not path.is_file():
        raise artifacts.ArtifactError(f"{path}: missing, but {data.path} names it as its skeleton; "
                                      + _rerun_preprocess(data))
    if artifacts.sha256_file(path) != data.attrs.get("skeleton_sha256"):
        raise artifacts.ArtifactError(f"{path}: its SHA-256 is not the one {data.path} records; "
                                      + _rerun_preprocess(data))
    return path


def recorded_root_pose(data: artifacts.Artifact):
    """The held root ``data.h5`` records (attribute ``root_pose``)."""
    from tdbn.motion.export import RootPose

    if "root_pose" not in data.attrs:
        raise artifacts.ArtifactError(f"{data.path}: records no root pose (made by an older pipeline); "
                                      + _rerun_preprocess(data))
    pose = json.loads(data.attrs["root_pose"])
    return RootPose(float(pose["height"]), tuple(float(r) for r in pose["rotation"]), str(data.path))


def load_experiment(folder: str | Path) -> TrainedExperiment:
    """Read ``<folder>/{data,hidden,rbm,crbm}.h5`` and the skeleton the pipeline copied beside them."""
    from tdbn.motion.acclaim import read_asf

    folder = Path(folder)
    paths = experiment_paths(folder)
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        raise artifacts.ArtifactError(f"{', '.join(missing)}: missing; train the model first: "
                                      f"snakemake --cores 2 {paths['crbm']}")
    data = artifacts.read_artifact(paths["data"], "data")
    skeleton = skeleton_path(data)
    return TrainedExperiment(
        folder=folder, data=data, hidden=artifacts.read_artifact(paths["hidden"], "hidden")["hidden"],
        rbm=load_rbm(paths["rbm"]), crbm=load_crbm(paths["crbm"]), skeleton=read_asf(skeleton),
        skeleton_path=skeleton, root_pose=recorded_root_pose(data),
    )
