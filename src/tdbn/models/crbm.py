"""Conditional RBM over the bottom RBM's hidden states (the temporal layer).

Its visible layer is the RBM's ``H`` hidden units at time ``t`` (probabilities in
[0, 1], treated as logistic units), conditioned on the ``order`` previous states
through autoregressive weights (a *dynamic bias*); its hidden layer is the model's
small 2nd hidden layer, which holds the control units when a control is given
(thesis, chapter 4).
"""

from __future__ import annotations

import sys

import numpy as np
from sklearn.base import BaseEstimator
from scipy.linalg.blas import daxpy as _daxpy
from threadpoolctl import threadpool_limits

from tdbn.models.conditionals import CRBMConditionals, crbm_fitted_attributes, logistic_
from tdbn.models.rbm import TrainingDivergedError, accumulate_product_, check_hyperparameters, validate_frames

__all__ = ["ConditionalRBM", "TrainingDivergedError", "training_windows", "validate_sequences"]


def training_windows(sequence_index, order: int) -> np.ndarray:
    """Frames ``t`` whose ``order`` previous frames belong to the same sequence.

    Frames of a sequence must be consecutive rows. A window never straddles two
    clips: ``t`` is kept only if ``sequence_index[t - k] == sequence_index[t]`` for
    every ``k = 1 .. order``.

    Returns
    -------
    t : int array, shape (n_windows,), increasing
    """
    seq = np.asarray(sequence_index)
    if seq.ndim != 1:
        raise ValueError("sequence_index must be 1-D")
    if order < 0:
        raise ValueError("order must be >= 0")
    T = seq.shape[0]
    if T <= order:
        return np.zeros(0, dtype=np.intp)
    ok = np.ones(T - order, dtype=bool)
    for k in range(1, order + 1):
        ok &= seq[order - k : T - k] == seq[order:]
    return np.flatnonzero(ok) + order


class _Minibatch:
    """Preallocated buffers of one CRBM minibatch slot (the epoch loop allocates nothing)."""

    def __init__(self, nb, H, K2, order, clamped):
        self.nb, self.clamped = nb, clamped
        self.past = np.empty((nb, order * H))  # [v_{t-1}, ..., v_{t-order}]
        self.v0 = np.empty((nb, H))
        self.control = np.empty((nb, K2))
        self.dyn = np.empty((nb, H))
        self.h0 = np.empty((nb, K2))
        self.hs = np.empty((nb, K2))
        self.v1 = np.empty((nb, H))
        self.h1 = np.empty((nb, K2))
        self.diff = np.empty((nb, H))
        self.uniforms = None  # (cd_k, nb, K2) view, set by the caller

    def cd(self, A2, b, W, c) -> float:
        """CD-k statistics of this minibatch; returns ``sum (v0 - vk)^2``.

        ``A2`` is the stacked ``(order * H, H)`` autoregressive matrix. On return
        ``h_pos`` is ``p(h | v0)`` (free) or the control (clamped), ``v1`` the final
        reconstruction ``vk``, ``h1 = p(h | vk)`` (always unclamped) and
        ``diff = v0 - vk``.
        """
        np.dot(self.past, A2, out=self.dyn)  # dynamic bias b* = b + sum_k v_{t-k-1} A[k]
        self.dyn += b
        if self.clamped:
            h_pos = self.control
        else:
            np.dot(self.v0, W, out=self.h0)
            self.h0 += c
            h_pos = logistic_(self.h0)
        self.h_pos = h_pos
        h_drive, v1, h1 = h_pos, self.v1, self.h1
        last = len(self.uniforms) - 1
        for step, step_uniforms in enumerate(self.uniforms):
            if not (self.clamped and step == 0):
                np.less(step_uniforms, h_drive, out=self.hs)  # binary sample of the top
                h_drive = self.hs
            np.dot(h_drive, W.T, out=v1)
            v1 += self.dyn
            logistic_(v1)  # mean-field reconstruction of the binary visibles
            np.dot(v1, W, out=h1)
            h1 += c
            logistic_(h1)  # unclamped, also in clamped training
            if step < last:
                h_drive = h1
        np.subtract(self.v0, v1, out=self.diff)
        flat = self.diff.reshape(-1)
        return float(np.dot(flat, flat))


class _Updater:
    """Momentum + L2-decay update of the CRBM parameters from one minibatch's statistics.

    ``vel <- momentum vel + lr (grad - weight_decay P)``, ``P <- P + vel``, with
    ``grad`` the minibatch mean of the CD statistics (decay on ``A`` and ``W`` only).
    The 67,500-entry autoregressive update is fused into BLAS: one ``dgemm``
    (``vel_A <- momentum vel_A + lr / nb past^T diff``), one ``daxpy`` (decay) and
    one addition, instead of seven passes over the array.
    """

    def __init__(self, A2, b, W, c, learning_rate, momentum, weight_decay):
        self.A2, self.b, self.W, self.c = A2, b, W, c
        self.lr, self.mom, self.lr_decay = learning_rate, momentum, learning_rate * weight_decay
        self.vel_A, self.vel_b = np.zeros_like(A2), np.zeros_like(b)
        self.vel_W, self.vel_c = np.zeros_like(W), np.zeros_like(c)
        self.grad_W, self.neg_W = np.empty_like(W), np.empty_like(W)
        self.tmp_W = np.empty_like(W)
        self.grad_b, self.grad_c, self.tmp_c = np.empty_like(b), np.empty_like(c), np.empty_like(c)
        self._A_flat, self._vel_A_flat = A2.reshape(-1), self.vel_A.reshape(-1)

    def __call__(self, slot: _Minibatch) -> None:
        lr, mom, lr_decay = self.lr, self.mom, self.lr_decay
        step = lr / slot.nb
        # Autoregressive weights: vel_A <- mom vel_A + step past^T diff  (one dgemm).
        accumulate_product_(self.vel_A, step, slot.past, slot.diff, mom)
        if lr_decay:
            _daxpy(self._A_flat, self._vel_A_flat, a=-lr_decay)
        self.A2 += self.vel_A
        # Top weights: [<v0 h0> - <v1 h1>].
        np.dot(slot.v0.T, slot.h_pos, out=self.grad_W)
        np.dot(slot.v1.T, slot.h1, out=self.neg_W)
        self.grad_W -= self.neg_W
        self.grad_W *= step
        self.vel_W *= mom
        self.vel_W += self.grad_W
        np.multiply(self.W, lr_decay, out=self.tmp_W)
        self.vel_W -= self.tmp_W
        self.W += self.vel_W
        # Biases (no decay).
        np.sum(slot.diff, axis=0, out=self.grad_b)
        self.grad_b *= step
        self.vel_b *= mom
        self.vel_b += self.grad_b
        self.b += self.vel_b
        np.sum(slot.h_pos, axis=0, out=self.grad_c)
        np.sum(slot.h1, axis=0, out=self.tmp_c)
        self.grad_c -= self.tmp_c
        self.grad_c *= step
        self.vel_c *= mom
        self.vel_c += self.grad_c
        self.c += self.vel_c


def validate_sequences(model, visible, sequence_index, control):
    """``(V, windows, control)``: a conditional model's training input, checked.

    The one input check of fit for the CRBM and the visible CRBM: ``visible`` (T, D) by
    :func:`tdbn.models.rbm.validate_frames`, ``sequence_index`` (T,) clip labels (None: one
    sequence), the hyperparameters, ``control`` (T, n_hidden) or None, and at least one
    training window of ``order + 1`` frames.
    """
    V = validate_frames(model, visible, reset=True)
    seq = np.zeros(V.shape[0], dtype=np.intp) if sequence_index is None else np.asarray(sequence_index)
    if seq.shape != (V.shape[0],):
        raise ValueError(f"sequence_index must have shape ({V.shape[0]},), got {seq.shape}")
    check_hyperparameters(model, {"n_hidden": 0, "order": 1, "batch_size": 1, "n_epochs": 0, "cd_k": 1})
    if control is not None:
        control = np.asarray(control, dtype=np.float64)
        if control.shape != (V.shape[0], model.n_hidden):
            raise ValueError(
                f"control must have shape (T, n_hidden) = {(V.shape[0], model.n_hidden)}, "
                f"got {control.shape}"
            )
    windows = training_windows(seq, model.order)
    if windows.size == 0:
        raise ValueError(f"no training window: every sequence is shorter than order + 1 = {model.order + 1} "
                         f"frames (n_samples = {V.shape[0]})")
    return V, windows, control


class ConditionalRBM(CRBMConditionals, BaseEstimator):
    r"""Conditional RBM with logistic visibles, an autoregressive dynamic bias, and CD-k.

    Notation: visible ``v_t`` (H units, values in [0, 1]), top layer ``h`` (K2 binary
    units, the 2nd hidden layer / control units), past ``v_{t-1} .. v_{t-order}``.

    Orientation of the autoregressive weights (``autoregressive_``, shape
    ``(order, H, H)``): ``A[k][i, j]`` maps past unit ``i`` of the state ``k + 1``
    frames back to current unit ``j``, so the dynamic bias is::

        b*_t = b + sum_{k=0}^{order-1} v_{t-k-1} @ A[k]

    Energy given the past, and conditionals::

        E(v, h | past) = -v . b* - h . c - v^T W h
        p(v_j = 1 | h, past) = sigmoid(b*_j + sum_m W_jm h_m)
        p(h_m = 1 | v)       = sigmoid(c_m + sum_j v_j W_jm)

    Free energy (top layer summed out; the tests' gradient check)::

        F(v | past) = -v . b* - sum_m softplus(c_m + v . W[:, m])

    Contrastive divergence, per minibatch of ``B`` training windows:

    * free top layer (``control=None``): ``h0 = p(h | v0)``; a binary sample of it
      drives the reconstruction ``v1 = p(v | h0_s, past)`` (probabilities: the
      mean-field reconstruction of the binary visibles); ``h1 = p(h | v1)``.
    * clamped top layer (control given): ``h0 = control`` ("we can calculate
      <v h>_data directly because h is fixed to the gait parameter");
      ``v1 = p(v | h = control, past)``; ``h1 = p(h | v1)`` **unclamped** (the control
      layer is unclamped during the reconstruction step to get <v h>_recon).

    For ``k > 1`` the chain continues from a binary sample of ``h1`` (unclamped). Then::

        dW = <v0 h0^T> - <v1 h1^T>    dA[k] = <past_k^T (v0 - v1)>
        db = <v0 - v1>                dc = <h0 - h1>

    (``<.>`` the minibatch mean; ``past_k`` is the state ``k + 1`` frames back),
    i.e. ``-d/dθ [F(v0) - F(v1)]`` (free) or ``-d/dθ [E(v0, control) - F(v1)]``
    (clamped) with ``v1`` held fixed. Updates use
    momentum and L2 weight decay on ``W`` and ``A`` (not on biases), exactly as in
    :class:`tdbn.models.rbm.GaussianBernoulliRBM`. Initialisation: ``W`` and ``A``
    ``~ N(0, 0.01^2)`` (drawn in that order), biases 0; per epoch one permutation of
    the training windows and one call for all uniforms (``cd_k`` per window and top
    unit, drawn also when clamped training needs fewer).

    Parameters
    ----------
    n_hidden : int, default=20
        Top-layer size K2 (may be 0: a purely autoregressive logistic model). When a
        control is given to ``fit`` its width must equal ``n_hidden``.
    order : int, default=3
        Number of past states the dynamic bias depends on (at least 1).
    learning_rate, momentum, weight_decay, batch_size, n_epochs, cd_k, random_state,
    verbose, max_error
        As in :class:`tdbn.models.rbm.GaussianBernoulliRBM` (``n_epochs`` defaults to 100).

    Attributes
    ----------
    autoregressive_ : ndarray (order, H, H)
    weights_ : ndarray (H, K2)
    visible_bias_ : ndarray (H,)
    hidden_bias_ : ndarray (K2,)
    reconstruction_error_ : ndarray (n_epochs,)
        Mean squared error per visible unit between ``v0`` and its reconstruction.
    n_features_in_ : int
        H.
    """

    def __init__(
        self,
        n_hidden=20,
        order=3,
        learning_rate=1e-3,
        momentum=0.9,
        weight_decay=2e-4,
        batch_size=10,
        n_epochs=100,
        cd_k=1,
        random_state=None,
        verbose=False,
        max_error=1e6,
    ):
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

    @classmethod
    def from_arrays(cls, autoregressive, weights, visible_bias, hidden_bias, **params):
        """Rebuild a fitted model from stored arrays (e.g. the ``crbm.h5`` artefact)."""
        fitted = crbm_fitted_attributes(autoregressive, weights, visible_bias, hidden_bias)
        model = cls(n_hidden=fitted["weights_"].shape[1], order=fitted["autoregressive_"].shape[0], **params)
        vars(model).update(fitted)
        return model

    # ------------------------------------------------------------------- training
    def _validate(self, visible, sequence_index, control):
        return validate_sequences(self, visible, sequence_index, control)

    def fit(self, visible, sequence_index=None, control=None):
        """Train on the windows of ``visible`` (T, H) with clip labels ``sequence_index`` (T,).

        ``sequence_index`` None: the rows are one sequence. (In sklearn's estimator checks
        the target ``y`` takes this place: a window never spans two different labels.)

        ``control`` (T, K2) clamps the top layer to the given values (see the class
        docstring); ``None`` leaves it free.
        """
        V, windows, control = self._validate(visible, sequence_index, control)
        rng = np.random.default_rng(self.random_state)
        T, H = V.shape
        K2, order, cd_k = self.n_hidden, self.order, self.cd_k
        n_win = windows.size
        batch = min(self.batch_size, n_win)
        lr, mom = float(self.learning_rate), float(self.momentum)
        clamped = control is not None

        # Initialisation: weights N(0, 0.01^2), biases zero.
        W = rng.normal(0.0, 0.01, size=(H, K2))
        A2 = rng.normal(0.0, 0.01, size=(order * H, H))  # [A[0]; ...; A[order-1]]
        b, c = np.zeros(H), np.zeros(K2)
        self.n_features_in_ = H
        update = _Updater(A2, b, W, c, lr, mom, float(self.weight_decay))

        # Training windows: current frame, past frames (most recent first), control.
        cur_all = V[windows]
        past_all = np.empty((n_win, order * H))
        for k in range(order):
            past_all[:, k * H : (k + 1) * H] = V[windows - k - 1]
        ctrl_all = control[windows] if clamped else None

        order_buf = np.arange(n_win)
        uniforms = np.empty((cd_k, n_win, K2))
        slots = []
        for start in range(0, n_win, batch):
            nb = min(batch, n_win - start)
            slot = _Minibatch(nb, H, K2, order, clamped)
            slot.uniforms = uniforms[:, start : start + nb]
            slots.append((order_buf[start : start + nb], slot))
        errors = np.zeros(self.n_epochs)
        scale = 1.0 / (n_win * H)
        progress = None
        if self.verbose:
            from tqdm.auto import tqdm

            progress = tqdm(total=self.n_epochs, desc="CRBM", file=sys.stderr, unit="epoch")
        take = np.take
        try:
            with np.errstate(over="ignore", invalid="ignore"), threadpool_limits(1, "blas"):
                for epoch in range(self.n_epochs):
                    rng.shuffle(order_buf)
                    rng.random(out=uniforms)
                    sq_err = 0.0
                    for rows, slot in slots:
                        take(cur_all, rows, axis=0, out=slot.v0)
                        take(past_all, rows, axis=0, out=slot.past)
                        if clamped:
                            take(ctrl_all, rows, axis=0, out=slot.control)
                        sq_err += slot.cd(A2, b, W, c)
                        update(slot)
                    error = sq_err * scale
                    errors[epoch] = error
                    finite = np.isfinite(error) and np.isfinite(A2.sum() + W.sum() + b.sum())
                    if not finite or error > self.max_error:
                        raise TrainingDivergedError(
                            f"CRBM diverged at epoch {epoch + 1} of {self.n_epochs}: "
                            f"reconstruction error {error:g}"
                        )
                    if progress is not None:
                        progress.update(1)
                        progress.set_postfix(error=f"{error:.4g}", refresh=False)
        finally:
            if progress is not None:
                progress.close()
            self.autoregressive_ = A2.reshape(order, H, H)
            self.visible_bias_, self.weights_, self.hidden_bias_ = b, W, c
        self.reconstruction_error_ = errors
        return self
