"""A trained model read back from its artefacts: the one loader the stages, the player and tools use.

``rbm.h5`` and ``crbm.h5`` hold the fitted parameters (schema in :mod:`tdbn.artifacts`);
the estimators are rebuilt from them with ``from_arrays``, fitted and ready to transform
or to drive a :class:`tdbn.models.generator.Generator`. :func:`load_experiment` reads a
whole experiment folder (training data and both layers), as the fill-in command needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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


ARTEFACTS = ("data.h5", "rbm.h5", "crbm.h5")


@dataclass(frozen=True)
class TrainedExperiment:
    """A trained experiment's folder read back: its training data and the two layers."""

    folder: Path
    data: artifacts.Artifact  # data.h5: channels, normalisation, training frames, fps
    rbm: GaussianBernoulliRBM
    crbm: ConditionalRBM

    @property
    def channels(self) -> list[str]:
        return [str(c) for c in self.data["channels"]]

    @property
    def files(self) -> list[Path]:
        """The artefacts it was read from (the inputs of whatever is made from it)."""
        return [self.folder / name for name in ARTEFACTS]

    def normalize(self, angles_deg: np.ndarray) -> np.ndarray:
        """Degrees -> the model's normalised units (training mean and std of ``data.h5``)."""
        return (angles_deg - self.data["mean"]) / self.data["std"]

    def denormalize(self, normalized: np.ndarray) -> np.ndarray:
        return normalized * self.data["std"] + self.data["mean"]


def load_experiment(folder: str | Path) -> TrainedExperiment:
    """``results/<experiment>/`` (``data.h5``, ``rbm.h5``, ``crbm.h5``) as one trained model.

    Raises :class:`tdbn.artifacts.ArtifactError` naming the first artefact that is
    missing or off the contract.
    """
    folder = Path(folder)
    missing = [name for name in ARTEFACTS if not (folder / name).is_file()]
    if missing:
        raise artifacts.ArtifactError(
            f"{folder}: no {', '.join(missing)} (not a trained experiment's folder; "
            f"`snakemake {folder / 'crbm.h5'}` trains one)"
        )
    data = artifacts.read_artifact(folder / "data.h5", "data")
    return TrainedExperiment(folder, data, load_rbm(folder / "rbm.h5"), load_crbm(folder / "crbm.h5"))
