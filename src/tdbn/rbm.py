"""Block-sparse Gaussian-Bernoulli Restricted Boltzmann Machine (the bottom layer).

The visible layer holds one frame of normalised joint angles (Gaussian units of unit
variance), the hidden layer binary feature detectors. A boolean ``mask`` restricts
the connections; with :func:`block_mask` every visible unit connects only to the
hidden units of its own body part (thesis, figure 4.2).
"""

from __future__ import annotations

import sys
from numbers import Integral, Real

import numpy as np
from scipy.special import expit
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted
from threadpoolctl import threadpool_limits

__all__ = ["GaussianBernoulliRBM", "TrainingDivergedError", "block_mask"]


class TrainingDivergedError(ValueError):
    """Raised when contrastive-divergence training produces a non-finite or huge error.

    The message names the model and the (1-based) epoch, e.g.
    ``"RBM diverged at epoch 12: reconstruction error inf"``.
    """


def block_mask(part_of_visible, hidden_per_part: int, n_parts: int | None = None) -> np.ndarray:
    """Block connectivity mask: visible unit ``i`` sees only the hidden units of its part.

    Parameters
    ----------
    part_of_visible : array of int, shape (n_visible,)
        Body part ``0..P-1`` of every visible unit.
    hidden_per_part : int
        Hidden units per part; part ``p`` owns hidden units
        ``p * hidden_per_part ... (p + 1) * hidden_per_part - 1``.
    n_parts : int, optional
        Number of parts ``P``; defaults to ``max(part_of_visible) + 1``.

    Returns
    -------
    mask : bool array, shape (n_visible, P * hidden_per_part)
    """
    part = np.asarray(part_of_visible)
    if part.ndim != 1 or not np.issubdtype(part.dtype, np.integer):
        raise ValueError("part_of_visible must be a 1-D integer array")
    if hidden_per_part < 1:
        raise ValueError("hidden_per_part must be >= 1")
    if n_parts is None:
        n_parts = int(part.max()) + 1 if part.size else 0
    if part.size and (part.min() < 0 or part.max() >= n_parts):
        raise ValueError(f"parts must lie in 0..{n_parts - 1}")
    part_of_hidden = np.repeat(np.arange(n_parts), hidden_per_part)
    return part[:, None] == part_of_hidden[None, :]


def _sigmoid_(x: np.ndarray) -> np.ndarray:
    """In-place logistic function via ``(1 + tanh(x / 2)) / 2`` (about 2x faster than expit)."""
    x *= 0.5
    np.tanh(x, out=x)
    x *= 0.5
    x += 0.5
    return x


class _Workspace:
    """Preallocated minibatch buffers, so that the inner loop allocates nothing.

    Biases are folded into one augmented matrix ``Wa`` of shape
    ``(n_visible + 1, n_hidden + 1)``: ``Wa[:nv, :nh] = W``, ``Wa[:nv, nh] = b``,
    ``Wa[nv, :nh] = c`` (``Wa[nv, nh] = 0``), and the visible and hidden arrays carry
    a trailing column of ones. Then ``va @ Wa`` is ``[c + v W, *]``, ``ha @ Wa.T`` is
    ``[b + W h, *]`` and ``v0a^T h0a - v1a^T h1a`` holds the weight gradient with the
    visible-bias gradient in its last column and the hidden-bias gradient in its last
    row: one matrix product and one momentum update for all parameters.
    """

    def __init__(self, batch_size: int, n_visible: int, n_hidden: int, mask: np.ndarray):
        nv, nh = n_visible, n_hidden
        self.nv, self.nh = nv, nh
        grad_mask = np.zeros((nv + 1, nh + 1))
        grad_mask[:nv, :nh] = mask
        grad_mask[:nv, nh] = 1.0
        grad_mask[nv, :nh] = 1.0
        self.grad_mask = grad_mask
        self.decay_mask = np.zeros((nv + 1, nh + 1))
        self.decay_mask[:nv, :nh] = 1.0
        self.h0 = np.ones((batch_size, nh + 1))  # [p(h | v0), 1]
        self.hs = np.ones((batch_size, nh + 1))  # [binary sample, 1]
        self.v1 = np.ones((batch_size, nv + 1))  # [reconstruction b + W h, 1]
        self.h1 = np.ones((batch_size, nh + 1))  # [p(h | v1), 1]
        self.diff = np.empty((batch_size, nv + 1))
        self.grad = np.empty((nv + 1, nh + 1))
        self.neg = np.empty((nv + 1, nh + 1))

    def views(self, v0a, uniforms, scale):
        """Per-minibatch views ``(v0a, uniforms, h0, hs, v1, h1, diff, grad_scale)``.

        ``grad_scale`` is the gradient mask times ``scale / nb`` (the minibatch mean, and
        the learning rate when ``fit`` folds it in). Built once per minibatch slot, so the
        epoch loop does no slicing.
        """
        nb = v0a.shape[0]
        return (
            v0a,
            uniforms,
            self.h0[:nb],
            self.hs[:nb],
            self.v1[:nb],
            self.h1[:nb],
            self.diff[:nb],
            self.grad_mask * (scale / nb),
        )


class GaussianBernoulliRBM(TransformerMixin, BaseEstimator):
    r"""Gaussian-Bernoulli RBM with an optional connectivity mask, trained by CD-k.

    Energy (unit-variance Gaussian visibles ``v``, binary hiddens ``h``)::

        E(v, h) = sum_i (v_i - b_i)^2 / 2 - sum_j c_j h_j - sum_ij v_i W_ij h_j

    Conditionals::

        p(h_j = 1 | v) = sigmoid(c_j + sum_i v_i W_ij)
        p(v | h)       = Normal(b + W h, I)

    Free energy (used by the tests' gradient check)::

        F(v) = sum_i (v_i - b_i)^2 / 2 - sum_j softplus(c_j + v . W[:, j])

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

    (biases likewise, without decay). Weights outside the mask are zero at
    initialisation and stay exactly zero: their gradient is masked and their decay
    is ``weight_decay * 0``.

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

    Attributes
    ----------
    weights_ : ndarray (n_visible, n_hidden)
    visible_bias_ : ndarray (n_visible,)
    hidden_bias_ : ndarray (n_hidden,)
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
        random_state=None,
        verbose=False,
        max_error=1e6,
    ):
        self.n_hidden = n_hidden
        self.mask = mask
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.cd_k = cd_k
        self.random_state = random_state
        self.verbose = verbose
        self.max_error = max_error

    # ------------------------------------------------------------------ inference
    def transform(self, X):
        """Hidden probabilities ``p(h = 1 | v)``, shape ``(..., n_hidden)``."""
        check_is_fitted(self, "weights_")
        X = np.asarray(X, dtype=np.float64)
        return expit(X @ self.weights_ + self.hidden_bias_)

    def decode(self, hidden):
        """Gaussian mean ``b + W h`` of the visibles, shape ``(..., n_visible)``."""
        check_is_fitted(self, "weights_")
        hidden = np.asarray(hidden, dtype=np.float64)
        return hidden @ self.weights_.T + self.visible_bias_

    def free_energy(self, X):
        """``F(v) = sum (v - b)^2 / 2 - sum_j softplus(c_j + v . W[:, j])``, shape ``(...)``."""
        check_is_fitted(self, "weights_")
        X = np.asarray(X, dtype=np.float64)
        quadratic = 0.5 * np.sum((X - self.visible_bias_) ** 2, axis=-1)
        return quadratic - np.logaddexp(0.0, X @ self.weights_ + self.hidden_bias_).sum(axis=-1)

    @classmethod
    def from_arrays(cls, weights, visible_bias, hidden_bias, mask=None, **params):
        """Rebuild a fitted model from stored arrays (e.g. the ``rbm.h5`` artefact)."""
        weights = np.array(weights, dtype=np.float64)
        if weights.ndim != 2:
            raise ValueError("weights must be 2-D (n_visible, n_hidden)")
        mask_ = np.ones(weights.shape, bool) if mask is None else np.asarray(mask, bool)
        if mask_.shape != weights.shape:
            raise ValueError(f"mask shape {mask_.shape} != weights shape {weights.shape}")
        model = cls(n_hidden=weights.shape[1], mask=None if mask is None else mask_, **params)
        model.weights_ = weights
        model.visible_bias_ = np.array(visible_bias, dtype=np.float64).reshape(weights.shape[0])
        model.hidden_bias_ = np.array(hidden_bias, dtype=np.float64).reshape(weights.shape[1])
        model.mask_ = mask_.copy()
        model.n_features_in_ = weights.shape[0]
        model.reconstruction_error_ = np.empty(0)
        return model

    # ------------------------------------------------------------------- training
    def _validate(self, X):
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] == 0:
            raise ValueError(f"X must be a non-empty 2-D array (n_frames, n_visible), got {X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinity")
        for name in ("n_hidden", "batch_size", "n_epochs", "cd_k"):
            value = getattr(self, name)
            if not isinstance(value, Integral) or value < (0 if name == "n_epochs" else 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        for name in ("learning_rate", "momentum", "weight_decay", "max_error"):
            if not isinstance(getattr(self, name), Real):
                raise ValueError(f"{name} must be a real number")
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

    @staticmethod
    def _cd_gradient(Wa, views, ws: _Workspace) -> float:
        """CD-k gradient of one minibatch into ``ws.grad``; returns ``sum (v0 - vk)^2``.

        ``Wa`` is the augmented parameter matrix, ``views`` come from
        :meth:`_Workspace.views`: the minibatch ``v0a`` (B, n_visible + 1) with a
        trailing column of ones, the uniforms (cd_k, B, n_hidden + 1) that binarise the
        hidden samples (last column 0, so the ones column survives), the buffers, and
        the gradient scale. On return ``ws.grad`` is ``grad_scale * (v0a^T h0a -
        vka^T hka)``, i.e. ``scale`` times the masked minibatch-mean gradient
        ``[[gW, gb], [gc, 0]]`` without weight decay; ``v1`` holds the final
        reconstruction and ``h0`` / ``h1`` the positive / negative hidden probabilities.
        """
        v0a, uniforms, h0, hs, v1, h1, diff, grad_scale = views
        nv, nh = ws.nv, ws.nh
        np.dot(v0a, Wa, out=h0)
        _sigmoid_(h0)
        h0[:, nh] = 1.0
        hp = h0
        for step_uniforms in uniforms:
            np.less(step_uniforms, hp, out=hs)  # bool -> float64 sample; last column 1
            np.dot(hs, Wa.T, out=v1)  # [b + W h, junk]
            v1[:, nv] = 1.0
            np.dot(v1, Wa, out=h1)
            _sigmoid_(h1)
            h1[:, nh] = 1.0
            hp = h1
        grad, neg = ws.grad, ws.neg
        np.dot(v0a.T, h0, out=grad)
        np.dot(v1.T, h1, out=neg)
        grad -= neg
        grad *= grad_scale
        np.subtract(v0a, v1, out=diff)  # last column 0
        flat = diff.reshape(-1)
        return float(np.dot(flat, flat))

    def _initialise(self, X, mask, rng):
        n_visible = X.shape[1]
        self.weights_ = rng.normal(0.0, 0.01, size=(n_visible, self.n_hidden)) * mask
        self.visible_bias_ = X.mean(axis=0)
        self.hidden_bias_ = np.zeros(self.n_hidden)
        self.mask_ = mask
        self.n_features_in_ = n_visible

    @staticmethod
    def _augment(W, b, c):
        nv, nh = W.shape
        Wa = np.zeros((nv + 1, nh + 1))
        Wa[:nv, :nh] = W
        Wa[:nv, nh] = b
        Wa[nv, :nh] = c
        return Wa

    def fit(self, X, y=None):
        """Train by CD-k on the frames of ``X`` (n_frames, n_visible), in a random order every epoch."""
        X, mask = self._validate(X)
        rng = np.random.default_rng(self.random_state)
        self._initialise(X, mask, rng)
        n_frames, n_visible = X.shape
        n_hidden, batch = self.n_hidden, min(self.batch_size, n_frames)
        Wa = self._augment(self.weights_, self.visible_bias_, self.hidden_bias_)
        ws = _Workspace(batch, n_visible, n_hidden, mask)
        velocity = np.zeros_like(Wa)
        decay = ws.decay_mask * (self.learning_rate * self.weight_decay)
        decay_term = np.empty_like(Wa)
        lr, mom = float(self.learning_rate), float(self.momentum)
        Xa = np.ones((n_frames, n_visible + 1))
        Xa[:, :n_visible] = X
        shuffled = np.empty_like(Xa)
        uniforms = np.zeros((self.cd_k, n_frames, n_hidden + 1))
        batches = [
            ws.views(shuffled[start : start + batch], uniforms[:, start : start + batch], lr)
            for start in range(0, n_frames, batch)
        ]
        errors = np.zeros(self.n_epochs)
        scale = 1.0 / (n_frames * n_visible)
        cd_gradient = self._cd_gradient
        progress = None
        if self.verbose:
            from tqdm.auto import tqdm

            progress = tqdm(total=self.n_epochs, desc="RBM", file=sys.stderr, unit="epoch")
        try:
            # Minibatch products are tiny: BLAS threads cost more than they give.
            with np.errstate(over="ignore", invalid="ignore"), threadpool_limits(1, "blas"):
                for epoch in range(self.n_epochs):
                    order = rng.permutation(n_frames)
                    uniforms[:, :, :n_hidden] = rng.random((self.cd_k, n_frames, n_hidden))
                    np.take(Xa, order, axis=0, out=shuffled)
                    sq_err = 0.0
                    for views in batches:
                        sq_err += cd_gradient(Wa, views, ws)  # ws.grad = lr * gradient
                        # Momentum update of all parameters; decay on the weights only.
                        velocity *= mom
                        velocity += ws.grad
                        np.multiply(Wa, decay, out=decay_term)
                        velocity -= decay_term
                        Wa += velocity
                    error = sq_err * scale
                    errors[epoch] = error
                    if not (np.isfinite(error) and np.isfinite(Wa.sum())) or error > self.max_error:
                        raise TrainingDivergedError(
                            f"RBM diverged at epoch {epoch + 1} of {self.n_epochs}: "
                            f"reconstruction error {error:g}"
                        )
                    if progress is not None:
                        progress.update(1)
                        progress.set_postfix(error=f"{error:.4g}", refresh=False)
        finally:
            if progress is not None:
                progress.close()
            self.weights_ = np.ascontiguousarray(Wa[:n_visible, :n_hidden])
            self.visible_bias_ = Wa[:n_visible, n_hidden].copy()
            self.hidden_bias_ = Wa[n_visible, :n_hidden].copy()
        self.reconstruction_error_ = errors
        return self
