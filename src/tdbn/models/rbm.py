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

from scipy.linalg.blas import dgemm as _dgemm
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from tdbn.errors import TrainingDivergedError
from tdbn.models.conditionals import RBMConditionals, check_fitted, logistic_, rbm_fitted_attributes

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


def check_hyperparameters(model, integers: dict[str, int], reals=("learning_rate", "momentum",
                                                                   "weight_decay", "max_error")) -> None:
    """Raise ``ValueError`` naming a hyperparameter that is not an integer >= its least value or not real.

    ``integers`` maps each integer parameter to its least allowed value.
    """
    for name, least in integers.items():
        value = getattr(model, name)
        if not isinstance(value, Integral) or value < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    for name in reals:
        value = getattr(model, name)
        if not isinstance(value, Real):
            raise ValueError(f"{name} must be a real number, got {value!r}")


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


def accumulate_product_(out: np.ndarray, alpha: float, a: np.ndarray, b: np.ndarray, beta: float):
    """In place: ``out <- beta * out + alpha * a^T @ b`` (one BLAS ``dgemm``, no temporary).

    ``out`` (m, n), ``a`` (k, m) and ``b`` (k, n) are C-ordered float64; BLAS sees
    their transposes as Fortran-ordered arrays and writes ``out^T`` in place. Fuses
    a momentum update ``velocity <- momentum velocity + step * gradient`` with the
    product that computes the gradient. Returns ``out``.
    """
    result = _dgemm(alpha, b.T, a.T, beta, out.T, trans_b=1, overwrite_c=1)
    if result.ctypes.data != out.ctypes.data:  # pragma: no cover (the wrapper copied)
        out[...] = result.T
    return out


class _Minibatch:
    """Buffers of one minibatch slot, preallocated so that the epoch loop allocates nothing.

    Biases are folded into one augmented matrix ``Wa`` of shape
    ``(n_visible + 1, n_hidden + 1)``: ``Wa[:nv, :nh] = W``, ``Wa[:nv, nh] = b``,
    ``Wa[nv, :nh] = c``, ``Wa[nv, nh] = 0``; visible and hidden rows carry a trailing
    one. Then ``va @ Wa = [c + v W, *]`` and ``ha @ Wa.T = [b + W h, *]``. The positive
    and negative phases are stacked, ``sv = [v0a; v1a]`` and ``sh = [h0a; -h1a]``, so
    that the single product ``sv^T sh = v0a^T h0a - v1a^T h1a`` holds the weight
    gradient with the visible-bias gradient in its last column and the hidden-bias
    gradient in its last row: one product and one momentum update for all parameters.

    ``sv`` and ``sh`` have ``2 * B`` rows (``B`` the batch size): rows ``[0, nb)``
    are the positive phase, rows ``[B, B + nb)`` the negative phase; the rows of a
    short last minibatch beyond ``nb`` stay zero and add nothing to the product.
    """

    def __init__(self, sv, sh, nb: int, uniforms):
        B = sv.shape[0] // 2
        self.nb, self.nv, self.nh = nb, sv.shape[1] - 1, sh.shape[1] - 1
        self.sv, self.sh = sv, sh
        self.v0a, self.v1 = sv[:nb], sv[B : B + nb]
        self.h0, self.h1_neg = sh[:nb], sh[B : B + nb]
        self.v0a[:, self.nv] = 1.0
        self.v1[:, self.nv] = 1.0
        self.hs = np.ones((nb, self.nh + 1))  # [binary sample, 1]; ones column never written
        self.hk = np.empty((nb, self.nh + 1))  # p(h | v_k) of intermediate CD-k steps
        self.uniforms = uniforms  # (cd_k, nb, nh)

    @classmethod
    def alone(cls, v0, uniforms):
        """A slot with its own buffers, holding the minibatch ``v0`` (nb, n_visible)."""
        nb, nv = v0.shape
        nh = uniforms.shape[-1]
        slot = cls(np.zeros((2 * nb, nv + 1)), np.zeros((2 * nb, nh + 1)), nb, uniforms)
        slot.v0a[:, :nv] = v0
        return slot

    def phases(self, Wa: np.ndarray) -> None:
        """CD-k on ``self.v0a``: fills ``sv = [v0a; vka]`` and ``sh = [h0a; -hka]``.

        ``self.uniforms`` (cd_k, nb, n_hidden) binarise the hidden samples. On return
        ``v1`` holds the final reconstruction ``vk`` and ``h0`` / ``-h1_neg`` the
        positive / negative hidden probabilities; ``sv^T sh`` is the minibatch *sum*
        of the CD statistics (see :class:`_Updater`).
        """
        nv, nh = self.nv, self.nh
        h0, hs, v1, h1_neg = self.h0, self.hs[:, :nh], self.v1, self.h1_neg
        np.dot(self.v0a, Wa, out=h0)
        logistic_(h0)
        h0[:, nh] = 1.0
        hp = h0[:, :nh]
        last = len(self.uniforms) - 1
        for step, step_uniforms in enumerate(self.uniforms):
            np.less(step_uniforms, hp, out=hs)  # bool -> float64 binary sample
            np.dot(self.hs, Wa.T, out=v1)  # [b + W h, junk]
            v1[:, nv] = 1.0
            if step < last:
                np.dot(v1, Wa, out=self.hk)
                hp = logistic_(self.hk)[:, :nh]
        np.dot(v1, Wa, out=h1_neg)
        logistic_(h1_neg, -1.0)
        h1_neg[:, nh] = -1.0


class _Updater:
    """Momentum + L2-decay update of the augmented parameters ``Wa`` from one minibatch.

    ``vel <- mask * (momentum vel + lr / nb sv^T sh) - lr weight_decay D * Wa`` and
    ``Wa <- Wa + vel``, where ``sv^T sh`` is the minibatch sum of the CD statistics,
    ``mask`` the connectivity (ones on the bias row and column) and ``D`` selects the
    weights (no decay on biases). Since ``vel`` is zero off the mask, masking
    ``momentum vel + step gradient`` equals masking the gradient alone; this lets one
    ``dgemm`` compute the gradient and the momentum term together.
    """

    def __init__(self, Wa, grad_mask, learning_rate, momentum, weight_decay):
        self.Wa, self.grad_mask = Wa, grad_mask
        self.lr, self.mom = float(learning_rate), float(momentum)
        self.velocity = np.zeros_like(Wa)
        self.decay = np.zeros_like(Wa)
        nv, nh = Wa.shape[0] - 1, Wa.shape[1] - 1
        self.decay[:nv, :nh] = self.lr * weight_decay
        self.decay_term = np.empty_like(Wa)

    def __call__(self, slot: _Minibatch) -> None:
        velocity = self.velocity
        accumulate_product_(velocity, self.lr / slot.nb, slot.sv, slot.sh, self.mom)
        velocity *= self.grad_mask
        np.multiply(self.Wa, self.decay, out=self.decay_term)
        velocity -= self.decay_term
        self.Wa += velocity


class GaussianBernoulliRBM(RBMConditionals, TransformerMixin, BaseEstimator):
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

    Initialisation: ``W ~ N(0, 0.01^2)`` times the mask, visible bias = the data
    mean (zero for normalised data), hidden bias 0. Random draws, in order: the
    initial weights, then per epoch a permutation of the frames and all the
    uniforms that binarise that epoch's hidden samples (one call).

    Implementation: the minibatch loop is kept lean (see :class:`_Minibatch` and
    :class:`_Updater`): biases are folded into one augmented matrix, the positive
    and negative statistics come from a single stacked product fused with the
    momentum term in one BLAS ``dgemm``, every buffer is preallocated, an epoch's
    random numbers are drawn in one call, and BLAS runs single-threaded (these
    products are too small to gain from threads). The mask is applied densely.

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
        """Hidden probabilities ``p(h = 1 | v)`` of frames ``X`` (n_frames, n_visible): (n_frames, n_hidden).

        The estimator's entry validates ``X`` as scikit-learn does; the maths is
        :meth:`tdbn.models.conditionals.RBMConditionals.transform`.
        """
        return super().transform(validate_frames(self, X, reset=False))

    @classmethod
    def from_arrays(cls, weights, visible_bias, hidden_bias, mask=None, **params):
        """Rebuild a fitted model from stored arrays (e.g. the ``rbm.h5`` artefact)."""
        fitted = rbm_fitted_attributes(weights, visible_bias, hidden_bias, mask)
        model = cls(n_hidden=fitted["weights_"].shape[1], mask=None if mask is None else fitted["mask_"].copy(),
                    **params)
        vars(model).update(fitted)
        return model

    # ------------------------------------------------------------------- training
    def _validate(self, X):
        X = validate_frames(self, X, reset=True)
        check_hyperparameters(self, {"n_hidden": 1, "batch_size": 1, "n_epochs": 0, "cd_k": 1})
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

    @staticmethod
    def _grad_mask(mask):
        nv, nh = mask.shape
        grad_mask = np.zeros((nv + 1, nh + 1))
        grad_mask[:nv, :nh] = mask
        grad_mask[:nv, nh] = 1.0
        grad_mask[nv, :nh] = 1.0
        return grad_mask

    def fit(self, X, y=None):
        """Train by CD-k on the frames of ``X`` (n_frames, n_visible), in a random order every epoch."""
        X, mask = self._validate(X)
        rng = np.random.default_rng(self.random_state)
        self._initialise(X, mask, rng)
        n_frames, nv = X.shape
        nh, batch, cd_k = self.n_hidden, min(self.batch_size, n_frames), self.cd_k
        lr, mom = float(self.learning_rate), float(self.momentum)
        Wa = self._augment(self.weights_, self.visible_bias_, self.hidden_bias_)
        update = _Updater(Wa, self._grad_mask(mask), lr, mom, float(self.weight_decay))
        # All minibatch slots live in two big buffers: sv_all[i] = [v0a; v1a] of slot i.
        n_batches = -(-n_frames // batch)
        sv_all = np.zeros((n_batches, 2 * batch, nv + 1))
        sh_all = np.zeros((n_batches, 2 * batch, nh + 1))
        Xa = np.zeros((n_frames + 1, nv + 1))  # the data with a ones column, + a zero row
        Xa[:n_frames, :nv] = X
        Xa[:n_frames, nv] = 1.0
        # Frame order, padded with the zero row to fill the short last minibatch.
        order = np.full(n_batches * batch, n_frames)
        order[:n_frames] = np.arange(n_frames)
        shuffled = np.empty((n_batches * batch, nv + 1))
        uniforms = np.empty((cd_k, n_frames, nh))
        slots = []
        for i, start in enumerate(range(0, n_frames, batch)):
            nb = min(batch, n_frames - start)
            slot = _Minibatch(sv_all[i], sh_all[i], nb, uniforms[:, start : start + nb])
            slots.append((slot, slot.phases))
        positive = sv_all[:, :batch]
        shuffled_3d = shuffled.reshape(n_batches, batch, nv + 1)
        diff = np.empty((n_batches, batch, nv + 1))
        diff_flat = diff.reshape(-1)
        errors = np.zeros(self.n_epochs)
        scale = 1.0 / (n_frames * nv)
        progress = None
        if self.verbose:
            from tqdm.auto import tqdm

            progress = tqdm(total=self.n_epochs, desc="RBM", file=sys.stderr, unit="epoch")
        try:
            # Minibatch products are tiny: BLAS threads cost more than they give.
            with np.errstate(over="ignore", invalid="ignore"), threadpool_limits(1, "blas"):
                for epoch in range(self.n_epochs):
                    rng.shuffle(order[:n_frames])  # in place; the padding stays last
                    rng.random(out=uniforms)
                    np.take(Xa, order, axis=0, out=shuffled)
                    positive[...] = shuffled_3d
                    for slot, phases in slots:
                        phases(Wa)
                        update(slot)
                    # Reconstruction error of the epoch (ones columns cancel, padding is 0).
                    np.subtract(positive, sv_all[:, batch:], out=diff)
                    sq_err = float(np.dot(diff_flat, diff_flat))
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
            self.weights_ = np.ascontiguousarray(Wa[:nv, :nh])
            self.visible_bias_ = Wa[:nv, nh].copy()
            self.hidden_bias_ = Wa[nv, :nh].copy()
        self.reconstruction_error_ = errors
        return self
