"""A trained model read back from its artefacts: the one loader the stages, the player and tools use.

``rbm.h5`` and ``crbm.h5`` hold the fitted parameters (schema in :mod:`tdbn.artifacts`).
:func:`load_rbm` and :func:`load_crbm` return them as :class:`TrainedRBM` and
:class:`TrainedCRBM`: the models' conditionals (:mod:`tdbn.models.conditionals`, the
same code the estimators run) on the stored arrays, numpy only, so that a stage that
encodes or generates does not import scikit-learn. ``estimator()`` gives the fitted
scikit-learn estimator when one is needed (to train further, ``get_params``, ...).
A ``crbm.h5`` whose root attribute ``model`` is ``visible_crbm`` holds the baseline CRBM
on the angles (:class:`tdbn.models.visible_crbm.VisibleCRBM`), which has no RBM below it.
"""

from __future__ import annotations

from pathlib import Path

from tdbn import artifacts
from tdbn.models.conditionals import (
    CRBMConditionals, RBMConditionals, crbm_fitted_attributes, rbm_fitted_attributes,
)

__all__ = ["TrainedCRBM", "TrainedRBM", "load_crbm", "load_model", "load_rbm"]


class TrainedRBM(RBMConditionals):
    """A fitted block-sparse Gaussian RBM: ``transform``, ``decode``, ``free_energy``."""

    def __init__(self, weights, visible_bias, hidden_bias, mask=None):
        vars(self).update(rbm_fitted_attributes(weights, visible_bias, hidden_bias, mask))

    def estimator(self, **params):
        """The same model as a fitted :class:`tdbn.models.rbm.GaussianBernoulliRBM`."""
        from tdbn.models.rbm import GaussianBernoulliRBM

        return GaussianBernoulliRBM.from_arrays(self.weights_, self.visible_bias_, self.hidden_bias_,
                                                self.mask_, **params)


class TrainedCRBM(CRBMConditionals):
    """A fitted CRBM: ``dynamic_bias``, ``visible_probability``, ``top_probability``, energies."""

    def __init__(self, autoregressive, weights, visible_bias, hidden_bias):
        vars(self).update(crbm_fitted_attributes(autoregressive, weights, visible_bias, hidden_bias))

    @property
    def order(self) -> int:
        return self.autoregressive_.shape[0]

    def estimator(self, **params):
        """The same model as a fitted :class:`tdbn.models.crbm.ConditionalRBM`."""
        from tdbn.models.crbm import ConditionalRBM

        return ConditionalRBM.from_arrays(self.autoregressive_, self.weights_, self.visible_bias_,
                                          self.hidden_bias_, **params)


def load_rbm(path: str | Path) -> TrainedRBM:
    """The bottom RBM of ``rbm.h5``."""
    a = artifacts.read_artifact(path, "rbm")
    return TrainedRBM(a["weights"], a["visible_bias"], a["hidden_bias"], a["mask"])


def load_crbm(path: str | Path):
    """The temporal model of ``crbm.h5``: the TDBN's CRBM (:class:`TrainedCRBM`), or the visible CRBM baseline."""
    a = artifacts.read_artifact(path, "crbm")
    if a.attrs.get("model", "tdbn") == "visible_crbm":
        from tdbn.models.visible_crbm import VisibleCRBM  # the baseline only: keeps the TDBN path light

        if "past_to_hidden" not in a.datasets:
            raise artifacts.ArtifactError(f"{path}: a visible_crbm artefact without dataset 'past_to_hidden'")
        return VisibleCRBM.from_arrays(a["autoregressive"], a["past_to_hidden"], a["weights"],
                                       a["visible_bias"], a["hidden_bias"])
    return TrainedCRBM(a["autoregressive"], a["weights"], a["visible_bias"], a["hidden_bias"])


def load_model(crbm_path: str | Path, rbm_path: str | Path | None = None):
    """``(rbm or None, temporal model)``: what a :class:`~tdbn.models.generator.Generator` takes.

    The TDBN needs ``rbm_path``; the visible CRBM has no RBM (``None``: its state is the angles).
    """
    temporal = load_crbm(crbm_path)
    if not isinstance(temporal, TrainedCRBM):
        return None, temporal
    if rbm_path is None:
        raise artifacts.ArtifactError(f"{crbm_path}: a TDBN's CRBM needs its rbm.h5")
    return load_rbm(rbm_path), temporal
