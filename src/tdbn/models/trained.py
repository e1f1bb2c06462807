"""A trained model read back from its artefacts: the one loader the stages, the player and tools use.

``rbm.h5`` and ``crbm.h5`` hold the fitted parameters (schema in :mod:`tdbn.artifacts`);
the estimators are rebuilt from them with ``from_arrays``, fitted and ready to transform
or to drive a :class:`tdbn.models.generator.Generator`.
"""

from __future__ import annotations

from pathlib import Path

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
