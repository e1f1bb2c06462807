"""Contrastive-divergence training of the TDBN's two models, numpy and BLAS only.

The one training loop of each model: :class:`tdbn.models.rbm.GaussianBernoulliRBM` and
:class:`tdbn.models.crbm.ConditionalRBM` validate their input the scikit-learn way and
call :func:`fit_rbm` / :func:`fit_crbm`; the pipeline's training stages call them
directly, so a training job does not import scikit-learn (about a second per job, most
of it scikit-learn pulling in ``scipy.stats``). The maths is in the estimators' docstrings.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from scipy.linalg.blas import daxpy as _daxpy
from scipy.linalg.blas import dgemm as _dgemm
from scipy.linalg.blas import saxpy as _saxpy
from scipy.linalg.blas import sgemm as _sgemm
from threadpoolctl import threadpool_limits

from tdbn.errors import TrainingDivergedError
from tdbn.models.conditionals import PRECISIONS, logistic_, visible_std_of

__all__ = [
    "CDSettings", "EpochMonitor", "accumulate_product_", "block_mask", "check_hyperparameters",
    "fit_crbm", "fit_rbm", "fit_taylor_crbm", "fit_visible_autoregressive", "training_windows",
]


@dataclass(frozen=True)
class CDSettings:
    """The hyperparameters of one CD-k training, as the estimators name them."""

    n_hidden: int
    learning_rate: float = 1e-3
    momentum: float = 0.9
    weight_decay: float = 2e-4
    batch_size: int = 10
    n_epochs: int = 100
    cd_k: int = 1
    random_state: int | None = None
    verbose: bool = False
    max_error: float = 1e6
    order: int = 3  # the CRBM's only
    history_noise: float = 0.0  # the CRBM's only
    history_noise_final: float | None = None  # the CRBM's only: the noise's std at the last epoch (None: constant)
    precision: str = PRECISIONS[0]
    autoregressive_learning_rate: float = 1e-4  # a Taylor CRBM's only (fit_taylor_crbm)
    visible_units: str = "gaussian"  # a Taylor CRBM's only: "binary" for a second layer
    visible_std: float | tuple[float, ...] = 1.0  # the RBM's only: sigma of its Gaussian visibles
    persistent: bool = False  # the RBM's only: persistent CD (Tieleman 2008) instead of CD-k from the data
    sparsity_target: float = 0.1  # the RBM's only: the hidden units' mean activation the penalty pulls to
    sparsity_cost: float = 0.0  # the RBM's only: the penalty's weight on the hidden biases (0: none)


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


def block_mask(part_of_visible, hidden_per_part, n_parts: int | None = None) -> np.ndarray:
    """Block connectivity mask: visible unit ``i`` sees only the hidden units of its part.

    Parameters
    ----------
    part_of_visible : array of int, shape (n_visible,)
        Body part ``0..P-1`` of every visible unit.
    hidden_per_part : int or sequence of int, length P
        Hidden units per part, the same for every part or one count per part; the
        hidden units are the parts' blocks in order (with an int ``n``, part ``p`` owns
        ``p * n ... (p + 1) * n - 1``). A part no visible unit belongs to may have 0.
    n_parts : int, optional
        Number of parts ``P``; defaults to ``max(part_of_visible) + 1``.

    Returns
    -------
    mask : bool array, shape (n_visible, sum of the parts' hidden units)
    """
    part = np.asarray(part_of_visible)
    if part.ndim != 1 or not np.issubdtype(part.dtype, np.integer):
        raise ValueError("part_of_visible must be a 1-D integer array")
    if n_parts is None:
        n_parts = int(part.max()) + 1 if part.size else 0
    counts = np.broadcast_to(np.asarray(hidden_per_part), (n_parts,)) if np.ndim(hidden_per_part) == 0 \
        else np.asarray(hidden_per_part)
    if counts.shape != (n_parts,) or not np.issubdtype(counts.dtype, np.integer) or (counts < 0).any():
        raise ValueError(f"hidden_per_part must be an integer >= 1 or {n_parts} of them, one per part")
    if part.size and (part.min() < 0 or part.max() >= n_parts):
        raise ValueError(f"parts must lie in 0..{n_parts - 1}")
    unserved = np.flatnonzero(counts[np.unique(part)] == 0)
    if unserved.size:
        raise ValueError(f"part {int(np.unique(part)[unserved[0]])} has visible units but no hidden units")
    part_of_hidden = np.repeat(np.arange(n_parts), counts)
    return part[:, None] == part_of_hidden[None, :]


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


def accumulate_product_(out: np.ndarray, alpha: float, a: np.ndarray, b: np.ndarray, beta: float):
    """In place: ``out <- beta * out + alpha * a^T @ b`` (one BLAS ``gemm``, no temporary).

    ``out`` (m, n), ``a`` (k, m) and ``b`` (k, n) are C-ordered, all float64 (``dgemm``)
    or all float32 (``sgemm``); BLAS sees their transposes as Fortran-ordered arrays and
    writes ``out^T`` in place. Fuses a momentum update ``velocity <- momentum velocity +
    step * gradient`` with the product that computes the gradient. Returns ``out``.
    """
    gemm = _sgemm if out.dtype == np.float32 else _dgemm
    out_t = out.T
    result = gemm(alpha, b.T, a.T, beta, out_t, trans_b=1, overwrite_c=1)
    if result is not out_t:  # pragma: no cover (the wrapper copied; an identity test costs nothing, .ctypes 2 us)
        out[...] = result.T
    return out


class RBMMinibatch:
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
        self.hs = np.ones((nb, self.nh + 1), sv.dtype)  # [binary sample, 1]; ones column never written
        self.hk = np.empty((nb, self.nh + 1), sv.dtype)  # p(h | v_k) of intermediate CD-k steps
        self.uniforms = uniforms  # (cd_k, nb, nh)
        self.chain = None  # persistent CD: (nb, nv + 1) fantasy visibles [u, 1] the negative phase starts from
        self.chain_noise = None  # persistent CD: (nb, nv) standard normals, the chain's Gaussian visible sample

    @classmethod
    def alone(cls, v0, uniforms):
        """A slot with its own buffers, holding the minibatch ``v0`` (nb, n_visible)."""
        nb, nv = v0.shape
        nh = uniforms.shape[-1]
        slot = cls(np.zeros((2 * nb, nv + 1), v0.dtype), np.zeros((2 * nb, nh + 1), v0.dtype), nb, uniforms)
        slot.v0a[:, :nv] = v0
        return slot

    def phases(self, Wa: np.ndarray) -> None:
        """CD-k on ``self.v0a``: fills ``sv = [v0a; vka]`` and ``sh = [h0a; -hka]``.

        ``self.uniforms`` (cd_k, nb, n_hidden) binarise the hidden samples. On return
        ``v1`` holds the final reconstruction ``vk`` and ``h0`` / ``-h1_neg`` the
        positive / negative hidden probabilities; ``sv^T sh`` is the minibatch *sum*
        of the CD statistics (see :class:`RBMUpdater`).
        """
        nv, nh = self.nv, self.nh
        h0, hs, v1, h1_neg = self.h0, self.hs[:, :nh], self.v1, self.h1_neg
        np.dot(self.v0a, Wa, out=h0)
        logistic_(h0)
        h0[:, nh] = 1.0
        hp = h0[:, :nh]
        if self.chain is not None:  # persistent CD: the negative chain goes on from its last state
            np.dot(self.chain, Wa, out=self.hk)
            hp = logistic_(self.hk)[:, :nh]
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
        if self.chain is not None:  # the chain's next state: a sample of p(u | h), mean v1, unit variance
            np.add(v1[:, :nv], self.chain_noise, out=self.chain[:, :nv])


#: The sparsity penalty's running estimate of a hidden unit's mean activation forgets at this
#: rate per minibatch: ``q <- 0.9 q + 0.1 mean(h0)`` (Hinton 2010, "A practical guide", 11.1).
SPARSITY_DECAY = 0.9


class RBMUpdater:
    """Momentum + L2-decay update of the augmented parameters ``Wa`` from one minibatch.

    ``vel <- mask * (momentum vel + lr / nb sv^T sh) - lr weight_decay D * Wa`` and
    ``Wa <- Wa + vel``, where ``sv^T sh`` is the minibatch sum of the CD statistics,
    ``mask`` the connectivity (ones on the bias row and column) and ``D`` selects the
    weights (no decay on biases). Since ``vel`` is zero off the mask, masking
    ``momentum vel + step gradient`` equals masking the gradient alone; this lets one
    ``gemm`` compute the gradient and the momentum term together.
    """

    def __init__(self, Wa, grad_mask, learning_rate, momentum, weight_decay, sparsity_target=0.1,
                 sparsity_cost=0.0):
        self.Wa, self.grad_mask = Wa, grad_mask
        self.lr, self.mom = float(learning_rate), float(momentum)
        self.velocity = np.zeros_like(Wa)
        self.decay = np.zeros_like(Wa)
        nv, nh = Wa.shape[0] - 1, Wa.shape[1] - 1
        self.nv, self.nh = nv, nh
        self.decay[:nv, :nh] = self.lr * weight_decay
        self.decay_term = np.empty_like(Wa)
        self.sparsity_target, self.sparsity_step = float(sparsity_target), self.lr * float(sparsity_cost)
        self.activation = None  # the running estimate q of the hidden units' mean activation

    def __call__(self, slot: RBMMinibatch) -> None:
        velocity = self.velocity
        accumulate_product_(velocity, self.lr / slot.nb, slot.sv, slot.sh, self.mom)
        velocity *= self.grad_mask
        np.multiply(self.Wa, self.decay, out=self.decay_term)
        velocity -= self.decay_term
        if self.sparsity_step:
            self._sparsity(slot)
        self.Wa += velocity

    def _sparsity(self, slot: RBMMinibatch) -> None:
        """Add the sparsity penalty's step ``lr cost (p - q)`` to the hidden biases' velocity."""
        batch_mean = slot.h0[:, : self.nh].mean(axis=0)
        if self.activation is None:
            self.activation = batch_mean
        else:
            self.activation *= SPARSITY_DECAY
            self.activation += (1.0 - SPARSITY_DECAY) * batch_mean
        self.velocity[self.nv, : self.nh] += self.sparsity_step * (self.sparsity_target - self.activation)


class EpochMonitor:
    """The per-epoch bookkeeping every CD training loop shares: the error history, the
    divergence guard and the optional tqdm bar (``with EpochMonitor(...) as monitor``).

    :meth:`record` stores epoch ``epoch``'s reconstruction error and raises
    :class:`TrainingDivergedError` if it, or the parameters (``finite`` False), went
    non-finite, or the error exceeds ``max_error``.
    """

    def __init__(self, model: str, n_epochs: int, max_error: float, verbose: bool):
        self.model, self.n_epochs, self.max_error = model, n_epochs, max_error
        self.errors = np.zeros(n_epochs)
        self.progress = None
        if verbose:
            from tqdm.auto import tqdm

            self.progress = tqdm(total=n_epochs, desc=model, file=sys.stderr, unit="epoch")

    def __enter__(self) -> EpochMonitor:
        return self

    def __exit__(self, *exc) -> None:
        if self.progress is not None:
            self.progress.close()

    def record(self, epoch: int, error: float, finite: bool = True) -> None:
        self.errors[epoch] = error
        if not (finite and np.isfinite(error)) or error > self.max_error:
            raise TrainingDivergedError(
                f"{self.model} diverged at epoch {epoch + 1} of {self.n_epochs}: reconstruction error {error:g}"
            )
        if self.progress is not None:
            self.progress.update(1)
            self.progress.set_postfix(error=f"{error:.4g}", refresh=False)


class EpochUniforms:
    """An epoch's uniforms, drawn in float64 at any precision (one random stream, so a
    float32 training is the float64 one rounded) and held in the training's ``dtype``.

    ``values`` is the array the minibatch slots take views of; :meth:`draw` refills it.
    """

    def __init__(self, shape, dtype):
        self.draws = np.empty(shape)
        self.values = self.draws if np.dtype(dtype) == self.draws.dtype else np.empty(shape, dtype)

    def draw(self, rng) -> None:
        rng.random(out=self.draws)
        if self.values is not self.draws:
            self.values[...] = self.draws

    def draw_normal(self, rng) -> None:
        """Refill with standard normals instead (persistent CD's Gaussian visible samples)."""
        rng.standard_normal(out=self.draws)
        if self.values is not self.draws:
            self.values[...] = self.draws


def _augment(W, b, c, dtype=np.float64):
    nv, nh = W.shape
    Wa = np.zeros((nv + 1, nh + 1), dtype)
    Wa[:nv, :nh] = W
    Wa[:nv, nh] = b
    Wa[nv, :nh] = c
    return Wa


def _grad_mask(mask, dtype=np.float64):
    nv, nh = mask.shape
    grad_mask = np.zeros((nv + 1, nh + 1), dtype)
    grad_mask[:nv, :nh] = mask
    grad_mask[:nv, nh] = 1.0
    grad_mask[nv, :nh] = 1.0
    return grad_mask


def fit_rbm(settings, X: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    """CD-k training of the Gaussian-Bernoulli RBM on frames ``X`` (n_frames, n_visible), a
    random order every epoch; the maths is :class:`tdbn.models.rbm.GaussianBernoulliRBM`'s.

    ``settings`` carries the estimator's hyperparameters as attributes (the estimator
    itself, or a :class:`CDSettings`); ``X`` float64 and finite, ``mask`` bool
    (n_visible, n_hidden). With ``settings.precision`` float32 the parameters, data and
    products are single precision; the random draws stay float64 (the same stream) and
    are rounded once an epoch. ``settings.visible_std`` (``sigma``, a number or one per
    visible; absent: 1) is the Gaussians' std: the loop trains the unit-variance RBM on
    ``X / sigma`` (the same model, its visible bias ``b / sigma``) and the bias comes back
    times ``sigma``; at ``sigma = 1`` this is bitwise the unit-variance training. Returns
    the fitted attributes, float64 whatever the precision (``weights_``, ``visible_bias_``,
    ``hidden_bias_``, ``visible_std_``, ``mask_``, ``n_features_in_``,
    ``reconstruction_error_``, the last in the data's units).
    """
    dtype = np.dtype(settings.precision)
    sigma = visible_std_of(getattr(settings, "visible_std", None), X.shape[1])
    unit = bool(np.all(sigma == 1.0))
    if not unit:
        X = X / sigma
    rng = np.random.default_rng(settings.random_state)
    # Initialisation: W ~ N(0, 0.01^2) on the mask, visible bias the data mean, hidden bias 0.
    W = rng.normal(0.0, 0.01, size=(X.shape[1], settings.n_hidden)) * mask
    n_frames, nv = X.shape
    nh, batch, cd_k = settings.n_hidden, min(settings.batch_size, n_frames), settings.cd_k
    lr, mom = float(settings.learning_rate), float(settings.momentum)
    Wa = _augment(W, X.mean(axis=0), np.zeros(nh), dtype)
    update = RBMUpdater(Wa, _grad_mask(mask, dtype), lr, mom, float(settings.weight_decay),
                        getattr(settings, "sparsity_target", 0.1), getattr(settings, "sparsity_cost", 0.0))
    persistent = bool(getattr(settings, "persistent", False))
    # All minibatch slots live in two big buffers: sv_all[i] = [v0a; v1a] of slot i.
    n_batches = -(-n_frames // batch)
    sv_all = np.zeros((n_batches, 2 * batch, nv + 1), dtype)
    sh_all = np.zeros((n_batches, 2 * batch, nh + 1), dtype)
    Xa = np.zeros((n_frames + 1, nv + 1), dtype)  # the data with a ones column, + a zero row
    Xa[:n_frames, :nv] = X
    Xa[:n_frames, nv] = 1.0
    # Frame order, padded with the zero row to fill the short last minibatch.
    order = np.full(n_batches * batch, n_frames)
    order[:n_frames] = np.arange(n_frames)
    shuffled = np.empty((n_batches * batch, nv + 1), dtype)
    epoch_uniforms = EpochUniforms((cd_k, n_frames, nh), dtype)
    uniforms = epoch_uniforms.values
    if persistent:  # one set of `batch` fantasy chains for every minibatch, started at the data
        chain = np.zeros((batch, nv + 1), dtype)
        chain[:, nv] = 1.0
        chain_noise = EpochUniforms((n_frames, nv), dtype)  # standard normals, drawn like the uniforms
        reconstruction = np.empty((n_frames, nh + 1), dtype)
    slots = []
    for i, start in enumerate(range(0, n_frames, batch)):
        nb = min(batch, n_frames - start)
        slot = RBMMinibatch(sv_all[i], sh_all[i], nb, uniforms[:, start : start + nb])
        if persistent:
            slot.chain, slot.chain_noise = chain[:nb], chain_noise.values[start : start + nb]
        slots.append((slot, slot.phases))
    positive = sv_all[:, :batch]
    shuffled_3d = shuffled.reshape(n_batches, batch, nv + 1)
    diff = np.empty((n_batches, batch, nv + 1), dtype)
    diff_flat = diff.reshape(-1)
    scale = 1.0 / (n_frames * nv)
    sigma_augmented = None if unit else np.append(sigma, 0.0).astype(dtype)  # the error in the data's units
    monitor = EpochMonitor("RBM", settings.n_epochs, settings.max_error, settings.verbose)
    with monitor:
        # Minibatch products are tiny: BLAS threads cost more than they give.
        with np.errstate(over="ignore", invalid="ignore"), threadpool_limits(1, "blas"):
            for epoch in range(settings.n_epochs):
                rng.shuffle(order[:n_frames])  # in place; the padding stays last
                epoch_uniforms.draw(rng)
                if persistent:
                    chain_noise.draw_normal(rng)
                np.take(Xa, order, axis=0, out=shuffled)
                positive[...] = shuffled_3d
                if persistent and epoch == 0:
                    chain[...] = shuffled[:batch]
                for slot, phases in slots:
                    phases(Wa)
                    update(slot)
                if persistent:
                    # The negative phase is the chains', not a reconstruction of the data: the
                    # epoch's error is the mean-field round trip's, data -> p(h | u) -> b + W p.
                    np.dot(Xa[:n_frames], Wa, out=reconstruction)
                    logistic_(reconstruction)
                    reconstruction[:, nh] = 1.0
                    positive_flat = diff.reshape(-1, nv + 1)[:n_frames]
                    np.dot(reconstruction, Wa.T, out=positive_flat)
                    positive_flat -= Xa[:n_frames]
                    positive_flat[:, nv] = 0.0
                    diff.reshape(-1, nv + 1)[n_frames:] = 0.0
                else:
                    # Reconstruction error of the epoch (ones columns cancel, padding is 0).
                    np.subtract(positive, sv_all[:, batch:], out=diff)
                if sigma_augmented is not None:
                    diff *= sigma_augmented
                sq_err = float(np.dot(diff_flat, diff_flat))
                monitor.record(epoch, sq_err * scale, np.isfinite(Wa.sum()))
    return {
        "weights_": np.array(Wa[:nv, :nh], dtype=np.float64),
        "visible_bias_": np.array(Wa[:nv, nh], dtype=np.float64) * sigma,
        "hidden_bias_": np.array(Wa[nv, :nh], dtype=np.float64), "visible_std_": sigma, "mask_": mask, "n_features_in_": nv, "reconstruction_error_": monitor.errors,
    }


class CRBMMinibatch:
    """Preallocated buffers of one CRBM minibatch slot (the epoch loop allocates nothing)."""

    def __init__(self, nb, H, K2, order, clamped, dtype=np.float64):
        self.nb, self.clamped = nb, clamped
        self.past = np.empty((nb, order * H), dtype)  # [v_{t-1}, ..., v_{t-order}]
        self.v0 = np.empty((nb, H), dtype)
        self.control = np.empty((nb, K2), dtype)
        self.dyn = np.empty((nb, H), dtype)
        self.h0 = np.empty((nb, K2), dtype)
        self.hs = np.empty((nb, K2), dtype)
        self.v1 = np.empty((nb, H), dtype)
        self.h1 = np.empty((nb, K2), dtype)
        self.diff = np.empty((nb, H), dtype)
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


class CRBMUpdater:
    """Momentum + L2-decay update of the CRBM parameters from one minibatch's statistics.

    ``vel <- momentum vel + lr (grad - weight_decay P)``, ``P <- P + vel``, with
    ``grad`` the minibatch mean of the CD statistics (decay on ``A`` and ``W`` only).
    The 67,500-entry autoregressive update is fused into BLAS: one ``gemm``
    (``vel_A <- momentum vel_A + lr / nb past^T diff``), one ``axpy`` (decay) and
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
        self._axpy = _saxpy if A2.dtype == np.float32 else _daxpy

    def __call__(self, slot: CRBMMinibatch) -> None:
        lr, mom, lr_decay = self.lr, self.mom, self.lr_decay
        step = lr / slot.nb
        # Autoregressive weights: vel_A <- mom vel_A + step past^T diff  (one gemm).
        accumulate_product_(self.vel_A, step, slot.past, slot.diff, mom)
        if lr_decay:
            self._axpy(self._A_flat, self._vel_A_flat, a=-lr_decay)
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


def fit_crbm(settings, V: np.ndarray, windows: np.ndarray, control: np.ndarray | None) -> dict[str, np.ndarray]:
    """CD-k training of the conditional RBM on the windows ``t`` of ``V`` (T, H) (see
    :func:`training_windows`); the maths is :class:`tdbn.models.crbm.ConditionalRBM`'s.

    ``settings`` carries the hyperparameters (``n_hidden``, ``order``, ...) as attributes;
    ``control`` (T, n_hidden) clamps the top layer, None leaves it free. ``settings.precision``
    as in :func:`fit_rbm` (the history noise, too, is drawn in float64; its std moves linearly
    from ``history_noise`` at the first epoch to ``history_noise_final`` at the last, constant
    when that is None). Returns the fitted
    attributes, float64 (``autoregressive_``, ``weights_``, ``visible_bias_``,
    ``hidden_bias_``, ``n_features_in_``, ``reconstruction_error_``).
    """
    dtype = np.dtype(settings.precision)
    rng = np.random.default_rng(settings.random_state)
    T, H = V.shape
    K2, order, cd_k = settings.n_hidden, settings.order, settings.cd_k
    n_win = windows.size
    batch = min(settings.batch_size, n_win)
    lr, mom = float(settings.learning_rate), float(settings.momentum)
    clamped = control is not None
    noise = float(settings.history_noise)
    if noise < 0:
        raise ValueError(f"history_noise must be >= 0, got {noise}")
    final = getattr(settings, "history_noise_final", None)
    final = noise if final is None else float(final)
    if final < 0:
        raise ValueError(f"history_noise_final must be >= 0, got {final}")
    # the noise's std per epoch: linear from history_noise at the first to history_noise_final at the last
    noise_by_epoch = np.linspace(noise, final, settings.n_epochs) if settings.n_epochs > 1 else np.array([noise])
    noise = max(noise, final)  # nonzero: the history is perturbed in some epoch
    # the noise has its own stream: the main draws (order, samples) are the same with or without it
    noise_rng = None
    if noise:
        seed = settings.random_state
        noise_rng = (np.random.default_rng([int(seed), 1]) if isinstance(seed, Integral)
                     else rng.spawn(1)[0])  # a Generator or None: a child stream (spawning draws nothing)

    # Initialisation: weights N(0, 0.01^2), biases zero.
    W = rng.normal(0.0, 0.01, size=(H, K2)).astype(dtype, copy=False)
    A2 = rng.normal(0.0, 0.01, size=(order * H, H)).astype(dtype, copy=False)  # [A[0]; ...; A[order-1]]
    b, c = np.zeros(H, dtype), np.zeros(K2, dtype)
    update = CRBMUpdater(A2, b, W, c, lr, mom, float(settings.weight_decay))

    # Training windows: current frame, past frames (most recent first), control.
    cur_all = V[windows].astype(dtype, copy=False)
    past_all = np.empty((n_win, order * H), dtype)
    for k in range(order):
        past_all[:, k * H : (k + 1) * H] = V[windows - k - 1]
    ctrl_all = control[windows].astype(dtype, copy=False) if clamped else None

    order_buf = np.arange(n_win)
    epoch_uniforms = EpochUniforms((cd_k, n_win, K2), dtype)
    uniforms = epoch_uniforms.values
    noise_draws = np.empty((batch, order * H)) if noise else None  # float64 at any precision, like the uniforms
    slots = []
    for start in range(0, n_win, batch):
        nb = min(batch, n_win - start)
        slot = CRBMMinibatch(nb, H, K2, order, clamped, dtype)
        slot.uniforms = uniforms[:, start : start + nb]
        slots.append((order_buf[start : start + nb], slot))
    scale = 1.0 / (n_win * H)
    monitor = EpochMonitor("CRBM", settings.n_epochs, settings.max_error, settings.verbose)
    take = np.take
    with monitor:
        with np.errstate(over="ignore", invalid="ignore"), threadpool_limits(1, "blas"):
            for epoch in range(settings.n_epochs):
                rng.shuffle(order_buf)
                epoch_uniforms.draw(rng)
                epoch_noise = noise_by_epoch[epoch]
                sq_err = 0.0
                for rows, slot in slots:
                    take(cur_all, rows, axis=0, out=slot.v0)
                    take(past_all, rows, axis=0, out=slot.past)
                    if noise:  # a denoising history: the past perturbed (in [0, 1]), the frame to reconstruct not
                        drawn = noise_rng.standard_normal(out=noise_draws[: slot.nb])
                        drawn *= epoch_noise
                        slot.past += drawn  # rounded to the training's precision here
                        np.clip(slot.past, 0.0, 1.0, out=slot.past)
                    if clamped:
                        take(ctrl_all, rows, axis=0, out=slot.control)
                    sq_err += slot.cd(A2, b, W, c)
                    update(slot)
                monitor.record(epoch, sq_err * scale, np.isfinite(A2.sum() + W.sum() + b.sum()))
    return {
        "autoregressive_": np.asarray(A2.reshape(order, H, H), np.float64), "weights_": np.asarray(W, np.float64),
        "visible_bias_": np.asarray(b, np.float64), "hidden_bias_": np.asarray(c, np.float64), "n_features_in_": H,
        "reconstruction_error_": monitor.errors,
    }


def fit_taylor_crbm(settings, V: np.ndarray, windows: np.ndarray, control: np.ndarray | None) -> dict[str, np.ndarray]:
    """CD-k training of a Taylor CRBM layer on the windows ``t`` of ``V`` (T, D); the maths is
    :class:`tdbn.models.visible_crbm.VisibleCRBM`'s.

    ``control`` (T, C) or None: the inputs that bias the hidden units (``control_to_hidden_``
    (C, K), (0, K) without one). ``settings`` carries the hyperparameters as attributes
    (the estimator or a :class:`CDSettings`); ``settings.precision`` as in
    :func:`fit_rbm`. Returns the fitted attributes, float64.
    """
    dtype = np.dtype(settings.precision)
    binary = settings.visible_units == "binary"
    rng = np.random.default_rng(settings.random_state)
    T, D = V.shape
    K, order = settings.n_hidden, settings.order
    U = np.zeros((T, 0)) if control is None else control
    C = U.shape[1]
    W = rng.normal(0.0, 0.01, size=(D, K)).astype(dtype, copy=False)
    A = rng.normal(0.0, 0.01, size=(order * D, D)).astype(dtype, copy=False)  # [A[0]; ...; A[order-1]]
    B = rng.normal(0.0, 0.01, size=(order * D, K)).astype(dtype, copy=False)
    Cw = rng.normal(0.0, 0.01, size=(C, K)).astype(dtype, copy=False)
    a, c = np.zeros(D, dtype), np.zeros(K, dtype)
    params = (W, A, B, Cw, a, c)
    velocity = [np.zeros_like(p) for p in params]
    lr, lr_ar = float(settings.learning_rate), float(settings.autoregressive_learning_rate)
    rates = (lr, lr_ar, lr, lr, lr, lr)
    decayed = (True, True, True, True, False, False)
    mom, decay = float(settings.momentum), float(settings.weight_decay)
    current = V[windows].astype(dtype, copy=False)
    past = np.concatenate([V[windows - k - 1] for k in range(order)], axis=1).astype(dtype, copy=False)
    inputs = U[windows].astype(dtype, copy=False)
    n_win = windows.size
    with EpochMonitor("Taylor CRBM", settings.n_epochs, settings.max_error, settings.verbose) as monitor, \
            threadpool_limits(1, "blas"), np.errstate(over="ignore", invalid="ignore"):
        for epoch in range(settings.n_epochs):
            order_rows = rng.permutation(n_win)
            sq_err = 0.0
            for start in range(0, n_win, settings.batch_size):
                rows = order_rows[start : start + settings.batch_size]
                v0, p, u = current[rows], past[rows], inputs[rows]
                dyn_v = p @ A + a
                dyn_h = p @ B + u @ Cw + c
                h0 = logistic_(v0 @ W + dyn_h)
                h1 = h0
                for _ in range(settings.cd_k):
                    sample = (rng.random(h1.shape) < h1).astype(dtype)  # float64 draws at any precision
                    v1 = sample @ W.T + dyn_v
                    if binary:
                        logistic_(v1)
                    h1 = logistic_(v1 @ W + dyn_h)
                diff, dh = v0 - v1, h0 - h1
                sq_err += float(np.sum(diff * diff))
                nb = len(rows)
                grads = ((v0.T @ h0 - v1.T @ h1) / nb, p.T @ diff / nb, p.T @ dh / nb, u.T @ dh / nb,
                         diff.mean(axis=0), dh.mean(axis=0))
                for param, vel, grad, rate, decays in zip(params, velocity, grads, rates, decayed):
                    vel *= mom
                    vel += rate * (grad - decay * param) if decays else rate * grad
                    param += vel
            monitor.record(epoch, sq_err / (n_win * D), bool(np.isfinite(W.sum() + A.sum() + B.sum())))
    return {
        "weights_": np.asarray(W, np.float64), "autoregressive_": np.asarray(A.reshape(order, D, D), np.float64),
        "past_to_hidden_": np.asarray(B.reshape(order, D, K), np.float64),
        "control_to_hidden_": np.asarray(Cw, np.float64), "visible_bias_": np.asarray(a, np.float64),
        "hidden_bias_": np.asarray(c, np.float64), "n_features_in_": D, "reconstruction_error_": monitor.errors,
    }


def fit_visible_autoregressive(decoded: np.ndarray, V: np.ndarray, windows: np.ndarray, order: int,
                               weight_decay: float) -> np.ndarray:
    """``G`` (order, D, D): the autoregressive weights from the past angles to the bottom RBM's
    visible bias that CD's update reaches with the RBM held fixed (:class:`tdbn.models.tdbn_ar.TDBNAutoregressive`).

    ``decoded`` (T, D) is the RBM's mean reconstruction ``b + W p(h | v_t)`` of every frame of
    ``V`` (T, D); over the windows ``t``, with ``P`` the past frames (most recent first) and
    ``R = V[t] - decoded[t]``, the fixed point of ``dG = P^T (R - P G) / n - weight_decay G``
    is the ridge solution ``(P^T P / n + weight_decay I) G = P^T R / n``.
    """
    P = np.concatenate([V[windows - k - 1] for k in range(order)], axis=1)
    R = V[windows] - decoded[windows]
    n, D = len(windows), V.shape[1]
    gram = P.T @ P / n + weight_decay * np.eye(order * D)
    return np.linalg.solve(gram, P.T @ R / n).reshape(order, D, D)
