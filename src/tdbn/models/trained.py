"""A trained model read back from its artefacts: the one loader the stages, the player and tools use.

``rbm.h5`` and ``crbm.h5`` hold the fitted parameters (schema in :mod:`tdbn.artifacts`);
the estimators are rebuilt from them with ``from_arrays``, fitted and ready to transform
or to drive a :class:`tdbn.models.generator.Generator`. A ``crbm.h5`` whose root
attribute ``model`` is ``visible_crbm`` holds the baseline CRBM on the angles
(:class:`tdbn.models.visible_crbm.VisibleCRBM`), which has no RBM below it.
"""

from __future__ import annotations

from pathlib import Path

from tdbn import artifacts
from tdbn.models.crbm import ConditionalRBM
from tdbn.models.rbm import GaussianBernoulliRBM
from tdbn.models.visible_crbm import VisibleCRBM


def load_rbm(path: str | Path) -> GaussianBernoulliRBM:
    """The bottom RBM of ``rbm.h5``."""
    a = artifacts.read_artifact(path, "rbm")
    return GaussianBernoulliRBM.from_arrays(a["weights"], a["visible_bias"], a["hidden_bias"], a["mask"])


def load_crbm(path: str | Path) -> ConditionalRBM | VisibleCRBM:
    """The temporal model of ``crbm.h5``: the TDBN's CRBM, or the visible CRBM baseline."""
    a = artifacts.read_artifact(path, "crbm")
    if a.attrs.get("model", "tdbn") == "visible_crbm":
        if "past_to_hidden" not in a.datasets:
            raise artifacts.ArtifactError(f"{path}: a visible_crbm artefact without dataset 'past_to_hidden'")
        return VisibleCRBM.from_arrays(a["autoregressive"], a["past_to_hidden"], a["weights"],
                                       a["visible_bias"], a["hidden_bias"])
    return ConditionalRBM.from_arrays(a["autoregressive"], a["weights"], a["visible_bias"], a["hidden_bias"])


def load_model(crbm_path: str | Path, rbm_path: str | Path | None = None):
    """``(rbm or None, temporal model)``: what a :class:`~tdbn.models.generator.Generator` takes.

    The TDBN needs ``rbm_path``; the visible CRBM has no RBM (``None``: its state is the angles).
    """
    temporal = load_crbm(crbm_path)
    if isinstance(temporal, VisibleCRBM):
        return None, temporal
    if rbm_path is None:
        raise artifacts.ArtifactError(f"{crbm_path}: a TDBN's CRBM needs its rbm.h5")
    return load_rbm(rbm_path), temporal
