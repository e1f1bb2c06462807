"""Block-sparse Gaussian-Bernoulli Restricted Boltzmann Machine (the bottom layer).

The visible layer holds one frame of normalised joint angles (Gaussian units, of unit
variance in the thesis, of a set std ``visible_std`` otherwise), the hidden layer binary
feature detectors. A boolean ``mask`` restricts
the connections; with :func:`block_mask` every visible unit connects only to the
hidden units of its own body part (thesis, figure 4.2).
"""

from __future__ import annotations

import numpy as np

from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from tdbn.errors import TrainingDivergedError
from tdbn.models.conditionals import RBMConditionals, check_fitted, check_precision, logistic_, rbm_fitted_attributes
from tdbn.models.training import accumulate_product_, block_mask, check_hyperparameters, fit_rbm

__all__ = [
    "GaussianBernoulliRBM",
    "TrainingDivergedError",
    "accumulate_product_",
    "block_mask",
    "check_fitted",
    "check_hyperparameters",
    "logistic_",
    "validate_frames",
]


def validate_frames(model, X, *, reset: bool) -> np.ndarray:
    """``X`` as a finite float64 (n_frames, n_features) array, checked by sklearn's own helpers.

    The one input check of every model here (RBM, CRBM, visible CRBM): 2-D, real, dense
    (sparse input is refused with sklearn's message), finite, at least one frame and one
    feature. ``reset=True`` (fit) records ``n_features_in_``; ``reset=False`` (after fit)
    first checks the model is fitted, then that the width matches ``n_features_in_``.
    Valid float64 input comes back unchanged (no copy), so results stay bitwise the same.
    """
    if not reset:
        check_is_fitted(model)
    return validate_data(model, X, reset=reset, dtype=np.float64)


class GaussianBernoulliRBM(RBMConditionals, TransformerMixin, BaseEstimator):
    r"""Gaussian-Bernoulli RBM with an optional connectivity mask, trained by CD-k.

    Energy (Gaussian visibles ``v`` of std ``sigma_i``, binary hiddens ``h``)::

        E(v, h) = sum_i (v_i - b_i)^2 / (2 sigma_i^2) - sum_j c_j h_j - sum_ij (v_i / sigma_i) W_ij h_j

    Conditionals::

        p(h_j = 1 | v) = sigmoid(c_j + sum_i (v_i / sigma_i) W_ij)
        p(v | h)       = Normal(b + sigma * (W h), diag(sigma^2))

    Free energy (used by the tests' gradient check)::

        F(v) = sum_i (v_i - b_i)^2 / (2 sigma_i^2) - sum_j softplus(c_j + (v / sigma) . W[:, j])

    The thesis's RBM has ``sigma = 1`` on data of unit variance. A smaller ``sigma`` says
    the data are less noisy than that, so that the hidden units must explain more of each
    frame. With ``u = v / sigma`` and ``b' = b / sigma`` the energy is the unit-variance
    one of ``u``: the training below runs on ``u`` and returns ``b = sigma b'``; the
    formulas that follow are those of ``u``.

    Contrastive divergence (one minibatch ``v0`` of ``B`` frames, ``k = cd_k``):
    ``h0 = p(h | v0)`` (probabilities, for the statistics); a binary sample
    ``h0_s ~ Bernoulli(h0)`` drives the reconstruction ``v1 = b + W h0_s``, the mean
    of the Gaussian ``p(v | h0_s)`` (standard practice for Gaussian RBMs: sampling
    the unit-variance noise only adds variance to the gradient); ``h1 = p(h | v1)``.
    For ``k > 1`` the chain continues from a sample of ``h1``. The gradient
    estimate is ``-d/dθ [F(v0) - F(v1)]`` with ``v1`` held fixed::

        gW = (v0^T h0 - v1^T h1) / B        (then multiplied by the mask)
        gb = mean(v0 - v1)                  gc = mean(h0 - h1)

    and the update, with momentum and L2 weight decay on the weights only::

        ΔW <- momentum ΔW + learning_rate (gW - weight_decay W);   W <- W + ΔW

    (biases likewise, without decay).

    Persistent CD (``persistent=True``, Tieleman 2008): the negative phase does not start
    from the minibatch but from ``B`` fantasy chains that carry on from one update to the
    next (started at the first minibatch): ``h ~ p(h | u_chain)``, ``v1 = b + W h``,
    ``h1 = p(h | v1)``, and the chain moves to a sample of ``p(u | h) = Normal(v1, 1)``.
    ``reconstruction_error_`` is then that of the mean-field round trip of the data.

    Sparsity (``sparsity_cost > 0``; Lee, Ekanadham and Ng 2008, Hinton 2010, 11): a running
    estimate ``q_j <- 0.9 q_j + 0.1 mean_B p(h_j | v0)`` of each hidden unit's mean
    activation, and ``learning_rate * sparsity_cost * (sparsity_target - q_j)`` added to its
    bias's step, pull the units' activations to ``sparsity_target``. Weights outside the mask are zero at
    initialisation and stay exactly zero: their gradient is masked and their decay
    is ``weight_decay * 0``.

    Initialisation: ``W ~ N(0, 0.01^2)`` times the mask, visible bias = the data
    mean (zero for normalised data), hidden bias 0. Random draws, in order: the
    initial weights, then per epoch a permutation of the frames and all the
    uniforms that binarise that epoch's hidden samples (one call).

    Implementation (:func:`tdbn.models.training.fit_rbm`, see its ``RBMMinibatch`` and
    ``RBMUpdater``): the minibatch loop is kept lean: biases are folded into one
    augmented matrix, the positive and negative statistics come from a single stacked
    product fused with the momentum term in one BLAS ``gemm``, every buffer is
    preallocated, an epoch's random numbers are drawn in one call, and BLAS runs
    single-threaded (these products are too small to gain from threads). The mask is applied densely.

    Parameters
    ----------
    n_hidden : int, default=150
        Number of binary hidden units.
    mask : bool array of shape (n_visible, n_hidden) or None, default=None
        Allowed connections (``None``: fully connected). See :func:`block_mask`.
    learning_rate : float, default=1e-3
        Step size applied to the minibatch-mean gradient.
    momentum : float, default=0.9
    weight_decay : float, default=2e-4
        L2 penalty coefficient on the weights.
    batch_size : int, default=10
        Frames per minibatch; the last minibatch of an epoch may be smaller.
    n_epochs : int, default=1000
        Sweeps over the training frames, each in a fresh random order.
    cd_k : int, default=1
        Gibbs steps of the negative phase.
    visible_std : float or array of shape (n_visible,), default=1.0
        Standard deviation ``sigma`` of the Gaussian visibles (1: the thesis).
    persistent : bool, default=False
        Persistent CD instead of CD-k from the data (the thesis: CD-1).
    sparsity_target : float in (0, 1), default=0.1
        Mean activation the sparsity penalty pulls every hidden unit to.
    sparsity_cost : float, default=0.0
        Weight of the sparsity penalty (0: none, the thesis).
    random_state : int, numpy.random.Generator or None, default=None
        Seed of the one ``numpy.random.Generator`` all draws (initial weights,
        frame orders, hidden samples) come from; the same seed gives bitwise
        identical weights.
    verbose : bool, default=False
        Show a tqdm progress bar over epochs on stderr (reconstruction error as
        postfix).
    max_error : float, default=1e6
        Divergence guard: an epoch whose reconstruction error exceeds it, or any
        non-finite error or parameter, raises :class:`TrainingDivergedError`.
    precision : {"float64", "float32"}, default="float64"
        Floating point of the training's parameters, data and products. float32
        halves the bytes every minibatch moves (about 1.5x faster at the thesis's
        shapes, ``python -m tdbn bench``); the random draws stay float64, so both
        precisions follow one random stream and differ only by rounding, which grows
        over the epochs into a different model. The fitted attributes are float64
        either way.

    Attributes
    ----------
    weights_ : ndarray (n_visible, n_hidden)
    visible_bias_ : ndarray (n_visible,)
    hidden_bias_ : ndarray (n_hidden,)
    visible_std_ : ndarray (n_visible,)
    mask_ : bool ndarray (n_visible, n_hidden)
    reconstruction_error_ : ndarray (n_epochs,)
        Mean squared error per visible unit between the data and its CD
        reconstruction, per epoch.
    n_features_in_ : int
    """

    def __init__(
        self,
        n_hidden=150,
        mask=None,
        learning_rate=1e-3,
        momentum=0.9,
        weight_decay=2e-4,
        batch_size=10,
        n_epochs=1000,
        cd_k=1,
        visible_std=1.0,
        persistent=False,
        sparsity_target=0.1,
        sparsity_cost=0.0,
        random_state=None,
        verbose=False,
        max_error=1e6,
        precision="float64",
    ):
        self.n_hidden = n_hidden
        self.mask = mask
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.cd_k = cd_k
        self.visible_std = visible_std
        self.persistent = persistent
        self.sparsity_target = sparsity_target
        self.sparsity_cost = sparsity_cost
        self.random_state = random_state
        self.verbose = verbose
        self.max_error = max_error
        self.precision = precision

    # ------------------------------------------------------------------ inference
    def transform(self, X):
        """Hidden probabilities ``p(h = 1 | v)`` of frames ``X`` (n_frames, n_visible): (n_frames, n_hidden).

        The estimator's entry validates ``X`` as scikit-learn does; the maths is
        :meth:`tdbn.models.conditionals.RBMConditionals.transform`.
        """
        return super().transform(validate_frames(self, X, reset=False))

    @classmethod
    def from_arrays(cls, weights, visible_bias, hidden_bias, mask=None, visible_std=None, **params):
        """Rebuild a fitted model from stored arrays (e.g. the ``rbm.h5`` artefact; ``visible_std``
        None: unit variance)."""
        fitted = rbm_fitted_attributes(weights, visible_bias, hidden_bias, mask, visible_std)
        model = cls(n_hidden=fitted["weights_"].shape[1], mask=None if mask is None else fitted["mask_"].copy(),
                    visible_std=fitted["visible_std_"].copy(), **params)
        vars(model).update(fitted)
        return model

    # ------------------------------------------------------------------- training
    def _validate(self, X):
        X = validate_frames(self, X, reset=True)
        check_hyperparameters(self, {"n_hidden": 1, "batch_size": 1, "n_epochs": 0, "cd_k": 1},
                              reals=("learning_rate", "momentum", "weight_decay", "max_error", "sparsity_target",
                                     "sparsity_cost"))
        if not 0.0 < self.sparsity_target < 1.0 or self.sparsity_cost < 0.0:
            raise ValueError(f"sparsity_target must lie in (0, 1) and sparsity_cost be >= 0, got "
                             f"{self.sparsity_target!r} and {self.sparsity_cost!r}")
        check_precision(self.precision)
        n_visible = X.shape[1]
        if self.mask is None:
            mask = np.ones((n_visible, self.n_hidden), dtype=bool)
        else:
            mask = np.array(self.mask, dtype=bool)
            if mask.shape != (n_visible, self.n_hidden):
                raise ValueError(
                    f"mask shape {mask.shape} != (n_visible, n_hidden) = {(n_visible, self.n_hidden)}"
                )
        return X, mask

    def fit(self, X, y=None):
        """Train by CD-k on the frames of ``X`` (n_frames, n_visible), in a random order every epoch
        (the loop: :func:`tdbn.models.training.fit_rbm`)."""
        X, mask = self._validate(X)
        vars(self).update(fit_rbm(self, X, mask))
        return self
