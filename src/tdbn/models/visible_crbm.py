"""Conditional RBM directly on the joint angles: the baseline the thesis argues against.

Taylor, Hinton and Roweis (NIPS 2006, 2007): Gaussian visibles of unit variance (the
normalised angles of frame ``t``), binary hidden units, and the ``order`` previous
frames acting through autoregressive visible-to-visible weights and directed
past-visible-to-hidden weights. When a control is given the hidden units are clamped
to it, exactly as the TDBN's CRBM clamps its top layer.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator

from tdbn.models.crbm import validate_sequences
from tdbn.models.conditionals import check_fitted, check_precision, logistic_
from tdbn.models.training import EpochMonitor

__all__ = ["VisibleCRBM"]


class VisibleCRBM(BaseEstimator):
    r"""Gaussian-Bernoulli CRBM on the angles, trained by CD-k.

    Notation: visible ``v_t`` (D real units of unit variance), hidden ``h`` (K binary
    units, the control units when a control is given), past ``v_{t-1} .. v_{t-order}``.
    ``A[k]`` (``autoregressive_``, (order, D, D)) maps the frame ``k + 1`` back to the
    visibles, ``B[k]`` (``past_to_hidden_``, (order, D, K)) to the hidden units::

        a*_t = a + sum_k v_{t-k-1} @ A[k]      (dynamic visible bias)
        c*_t = c + sum_k v_{t-k-1} @ B[k]      (dynamic hidden bias)
        E(v, h | past) = 1/2 ||v - a*||^2 - h . c* - v^T W h
        p(v | h, past)   = N(a* + W h, I)
        p(h_m = 1 | v, past) = sigmoid(c*_m + v . W[:, m])

    CD-k per minibatch, as :class:`tdbn.models.crbm.ConditionalRBM` does it: ``h0`` is
    ``p(h | v0, past)`` (free) or the control (clamped); a binary sample of ``h`` drives
    the mean reconstruction ``v1 = a* + W h`` (the Gaussian's mean, the usual
    mean-field reconstruction); ``h1 = p(h | v1, past)`` unclamped. Then::

        dW = <v0 h0^T> - <v1 h1^T>       dA[k] = <past_k^T (v0 - v1)>
        dB[k] = <past_k^T (h0 - h1)>     da = <v0 - v1>,  dc = <h0 - h1>

    with momentum and L2 weight decay on ``W``, ``A`` and ``B`` (not the biases).
    Initialisation: ``W``, ``A``, ``B`` ~ N(0, 0.01^2) (drawn in that order), biases 0.

    Parameters
    ----------
    n_hidden : int, default=20
        K: hidden units (the control's width when a control is given).
    order : int, default=3
    learning_rate, momentum, weight_decay, batch_size, n_epochs, cd_k, random_state,
    verbose, max_error, precision
        As in :class:`tdbn.models.crbm.ConditionalRBM` (``precision`` float32: parameters,
        data and products in single precision, the uniforms drawn in float64).

    Attributes
    ----------
    autoregressive_ : ndarray (order, D, D)
    past_to_hidden_ : ndarray (order, D, K)
    weights_ : ndarray (D, K)
    visible_bias_ : ndarray (D,)
    hidden_bias_ : ndarray (K,)
    reconstruction_error_ : ndarray (n_epochs,)
        Mean squared error per visible unit between ``v0`` and its reconstruction.
    n_features_in_ : int
        D.
    """

    def __init__(self, n_hidden=20, order=3, learning_rate=1e-3, momentum=0.9, weight_decay=2e-4,
                 batch_size=10, n_epochs=100, cd_k=1, random_state=None, verbose=False, max_error=1e6,
                 precision="float64"):
        self.n_hidden = n_hidden
        self.order = order
        self.learning_rate = learning_rate
        self.momentum = momentum
        self.weight_decay = weight_decay
        self.batch_size = batch_size
        self.n_epochs = n_epochs
        self.cd_k = cd_k
        self.random_state = random_state
        self.verbose = verbose
        self.max_error = max_error
        self.precision = precision

    # ----------------------------------------------------- the Generator's interface
    def _past_flat(self, past):
        check_fitted(self, "autoregressive_")
        past = np.asarray(past, dtype=np.float64)
        order, D = self.autoregressive_.shape[:2]
        if past.shape[-2:] != (order, D):
            raise ValueError(f"past must have shape (R, {order}, {D}), got {past.shape}")
        return past.reshape(past.shape[:-2] + (order * D,))

    def dynamic_bias(self, past, out=None):
        """``a* = a + sum_k past[:, k] @ A[k]``, shape (R, D); ``past[:, 0]`` is t-1."""
        flat = self._past_flat(past)
        if out is None:
            out = np.empty(flat.shape[:-1] + self.visible_bias_.shape)
        return self._frame_kernels().dynamic_bias(flat, out)

    def visible_probability(self, hidden, dynamic_bias, out=None):
        """The mean of ``p(v | h, past)``: ``a* + h @ W^T``, shape (R, D)."""
        hidden = np.asarray(hidden, dtype=np.float64)
        if out is None:
            out = np.empty(hidden.shape[:-1] + self.visible_bias_.shape)
        return self._frame_kernels().visible_probability(hidden, dynamic_bias, out)

    def top_probability(self, visible, out=None, past=None):
        """``p(h = 1 | v, past) = sigmoid(c* + v @ W)``, shape (R, K)."""
        visible = np.asarray(visible, dtype=np.float64)
        if out is None:
            out = np.empty(visible.shape[:-1] + self.hidden_bias_.shape)
        return self._frame_kernels().top_probability(visible, out, None if past is None else self._past_flat(past))

    # The unchecked per-frame kernels of the three methods above (the Generator's fast path).
    def _frame_kernels(self, dtype=np.float64) -> VisibleCRBMFrameKernels:
        """The Generator's per-frame kernels: this model's own (its visibles are Gaussian), in ``dtype``."""
        return VisibleCRBMFrameKernels(self, dtype)

    def sample_visible_(self, mean, rng, scratch):
        """A sample of ``N(mean, I)`` written over ``mean`` (``scratch`` a buffer of its shape)."""
        rng.standard_normal(out=scratch)
        mean += scratch
        return mean

    @classmethod
    def from_arrays(cls, autoregressive, past_to_hidden, weights, visible_bias, hidden_bias, **params):
        """Rebuild a fitted model from stored arrays (the ``crbm.h5`` of a visible CRBM)."""
        A = np.array(autoregressive, dtype=np.float64)
        if A.ndim != 3 or A.shape[1] != A.shape[2]:
            raise ValueError(f"autoregressive must have shape (order, D, D), got {A.shape}")
        order, D = A.shape[:2]
        W = np.array(weights, dtype=np.float64).reshape(D, -1)
        model = cls(n_hidden=W.shape[1], order=order, **params)
        model.autoregressive_ = A
        model.past_to_hidden_ = np.array(past_to_hidden, dtype=np.float64).reshape(order, D, W.shape[1])
        model.weights_ = W
        model.visible_bias_ = np.array(visible_bias, dtype=np.float64).reshape(D)
        model.hidden_bias_ = np.array(hidden_bias, dtype=np.float64).reshape(W.shape[1])
        model.n_features_in_ = D
        model.reconstruction_error_ = np.empty(0)
        return model

    # --------------------------------------------------------------------- training
    def _validate(self, visible, sequence_index, control):
        check_precision(self.precision)
        return validate_sequences(self, visible, sequence_index, control)

    def fit(self, visible, sequence_index=None, control=None):
        """Train on the windows of ``visible`` (T, D) with clip labels ``sequence_index`` (T,).

        ``control`` (T, K) clamps the hidden units to the given values; ``None`` leaves them free.
        """
        V, windows, control = self._validate(visible, sequence_index, control)
        dtype = np.dtype(self.precision)
        rng = np.random.default_rng(self.random_state)
        T, D = V.shape
        K, order = self.n_hidden, self.order
        W = rng.normal(0.0, 0.01, size=(D, K)).astype(dtype, copy=False)
        A = rng.normal(0.0, 0.01, size=(order * D, D)).astype(dtype, copy=False)  # [A[0]; ...; A[order-1]]
        B = rng.normal(0.0, 0.01, size=(order * D, K)).astype(dtype, copy=False)
        a, c = np.zeros(D, dtype), np.zeros(K, dtype)
        params = (W, A, B, a, c)
        velocity = [np.zeros_like(p) for p in params]
        decayed = (True, True, True, False, False)
        V = V.astype(dtype, copy=False)
        control = None if control is None else control.astype(dtype, copy=False)
        current = V[windows]
        past = np.concatenate([V[windows - k - 1] for k in range(order)], axis=1)
        n_win = windows.size
        lr, mom, decay = float(self.learning_rate), float(self.momentum), float(self.weight_decay)
        with EpochMonitor("visible CRBM", self.n_epochs, self.max_error, self.verbose) as monitor:
            with np.errstate(over="ignore", invalid="ignore"):
                for epoch in range(self.n_epochs):
                    order_rows = rng.permutation(n_win)
                    sq_err = 0.0
                    for start in range(0, n_win, self.batch_size):
                        rows = order_rows[start : start + self.batch_size]
                        v0, p = current[rows], past[rows]
                        dyn_v, dyn_h = p @ A + a, p @ B + c
                        h0 = control[windows[rows]] if control is not None else logistic_(v0 @ W + dyn_h)
                        h = h0
                        for step in range(self.cd_k):
                            if not (control is not None and step == 0):
                                h = (rng.random(h.shape) < h).astype(dtype)  # float64 draws at any precision
                            v1 = dyn_v + h @ W.T
                            h1 = logistic_(v1 @ W + dyn_h)
                            h = h1
                        diff = v0 - v1
                        sq_err += float(np.sum(diff * diff))
                        nb = len(rows)
                        grads = ((v0.T @ h0 - v1.T @ h1) / nb, p.T @ diff / nb, p.T @ (h0 - h1) / nb,
                                 diff.mean(axis=0), (h0 - h1).mean(axis=0))
                        for param, vel, grad, decays in zip(params, velocity, grads, decayed):
                            vel *= mom
                            vel += lr * (grad - decay * param) if decays else lr * grad
                            param += vel
                    monitor.record(epoch, sq_err / (n_win * D))
        self.autoregressive_ = np.asarray(A.reshape(order, D, D), np.float64)
        self.past_to_hidden_ = np.asarray(B.reshape(order, D, K), np.float64)
        self.weights_, self.visible_bias_, self.hidden_bias_ = (np.asarray(x, np.float64) for x in (W, a, c))
        self.reconstruction_error_ = monitor.errors
        return self


class VisibleCRBMFrameKernels:
    """A fitted visible CRBM's three conditionals, unchecked, into given buffers: the one
    implementation, which the estimator's methods and the Generator both run.

    ``dtype`` float64 (the default) takes the fitted arrays as they are (views, no copy);
    another dtype casts them once here, and the buffers passed in must be of that dtype.
    """

    def __init__(self, model: VisibleCRBM, dtype=np.float64):
        D, K = model.weights_.shape
        cast = np.dtype(dtype)
        self.stacked_autoregressive = model.autoregressive_.reshape(-1, D).astype(cast, copy=False)  # (order*D, D)
        self.stacked_past_to_hidden = model.past_to_hidden_.reshape(-1, K).astype(cast, copy=False)  # (order*D, K)
        self.weights = model.weights_.astype(cast, copy=False)  # (D, K)
        self.visible_bias = model.visible_bias_.astype(cast, copy=False)
        self.hidden_bias = model.hidden_bias_.astype(cast, copy=False)

    def dynamic_bias(self, past_flat, out):
        """``out <- a* = a + past_flat @ A_stacked``; ``past_flat`` (R, order * D)."""
        np.dot(past_flat, self.stacked_autoregressive, out=out)
        out += self.visible_bias
        return out

    def visible_probability(self, hidden, dynamic_bias, out):
        """``out <- a* + hidden @ W^T``, the mean of ``p(v | h, past)``."""
        np.dot(hidden, self.weights.T, out=out)
        out += dynamic_bias
        return out

    def top_probability(self, visible, out, past_flat):
        """``out <- sigmoid(c* + visible @ W)``, ``c* = c + past_flat @ B_stacked`` (``past_flat`` None: ``c``)."""
        np.dot(visible, self.weights, out=out)
        out += self.hidden_bias
        if past_flat is not None:
            out += past_flat @ self.stacked_past_to_hidden
        return logistic_(out)
