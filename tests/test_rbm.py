"""Tests of tdbn.models.rbm: the block-sparse Gaussian-Bernoulli RBM.

The gradient check runs the training code's own minibatch step (``RBMMinibatch`` then
``RBMUpdater`` with zero momentum and decay) and compares the parameter change with a
central finite difference of the free-energy difference ``F(v0) - F(v1)`` (``v1``
held fixed), computed here from the textbook formula, independently of the module.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from sklearn.base import clone

from rounding import assert_rounding_apart
from tdbn.models.rbm import GaussianBernoulliRBM, TrainingDivergedError, block_mask, logistic_
from tdbn.models.training import RBMMinibatch, RBMUpdater, _augment, _grad_mask


def _softplus(x):
    return np.logaddexp(0.0, x)


def _free_energy(v, W, b, c):
    """F(v) = sum (v - b)^2 / 2 - sum_j softplus(c_j + v . W[:, j]), per row."""
    return 0.5 * np.sum((v - b) ** 2, axis=-1) - _softplus(v @ W + c).sum(axis=-1)


def _toy_data(n_frames=60, n_visible=6, seed=0):
    """Two latent oscillators mixed into the visibles, plus a little noise, z-scored."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) / 8.0
    latent = np.stack([np.sin(t), np.cos(1.7 * t)], axis=1)
    X = latent @ rng.normal(size=(2, n_visible)) + 0.1 * rng.normal(size=(n_frames, n_visible))
    return (X - X.mean(0)) / X.std(0)


# ----------------------------------------------------------------------------- block mask


def test_block_mask_connects_each_visible_only_to_its_part():
    part = np.array([0, 0, 1, 2, 2, 2, 1])
    mask = block_mask(part, 4)
    assert mask.shape == (7, 12) and mask.dtype == bool
    for i, p in enumerate(part):
        expected = np.zeros(12, bool)
        expected[p * 4 : (p + 1) * 4] = True
        np.testing.assert_array_equal(mask[i], expected)
    # Every hidden unit is connected to the visibles of exactly one part.
    assert all(len(set(part[mask[:, j]])) == 1 for j in range(12))


def test_block_mask_gives_each_part_its_own_count_in_part_order():
    part = np.array([0, 1, 1, 2])
    mask = block_mask(part, [2, 3, 1])
    assert mask.shape == (4, 6)
    np.testing.assert_array_equal(mask.sum(axis=0), [1, 1, 2, 2, 2, 1])  # part 1 has two visibles
    np.testing.assert_array_equal(mask[0], [1, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(mask[3], [0, 0, 0, 0, 0, 1])
    with pytest.raises(ValueError, match="one per part"):
        block_mask(part, [2, 3])
    with pytest.raises(ValueError, match="part 1 has visible units but no hidden units"):
        block_mask(part, [2, 0, 1])
    with pytest.raises(ValueError, match="one per part"):
        block_mask(part, [2, -1, 1])


def test_block_mask_gives_a_part_without_visibles_no_hidden_units_and_refuses_none_for_one_with():
    part = np.array([0, 0, 2])
    mask = block_mask(part, [2, 0, 1])
    assert mask.shape == (3, 3) and mask[:2, :2].all() and mask[2, 2] and mask.sum() == 5
    with pytest.raises(ValueError, match="part 2 has visible units but no hidden units"):
        block_mask(part, [2, 1, 0])


def test_block_mask_rejects_bad_parts():
    with pytest.raises(ValueError):
        block_mask(np.array([0, 3]), 2, n_parts=3)
    with pytest.raises(ValueError):
        block_mask(np.array([0.0, 1.0]), 2)


# ----------------------------------------------------------------------------- fit


def test_fit_shapes_mask_and_attributes():
    X = _toy_data()
    part = np.array([0, 0, 1, 1, 2, 2])
    mask = block_mask(part, 3)
    rbm = GaussianBernoulliRBM(n_hidden=9, mask=mask, n_epochs=30, random_state=0).fit(X)
    assert rbm.weights_.shape == (6, 9)
    assert rbm.visible_bias_.shape == (6,) and rbm.hidden_bias_.shape == (9,)
    assert rbm.reconstruction_error_.shape == (30,)
    np.testing.assert_array_equal(rbm.mask_, mask)
    # Weights outside the mask are exactly zero after training; inside they moved.
    assert np.all(rbm.weights_[~mask] == 0.0)
    assert np.all(rbm.weights_[mask] != 0.0)
    assert rbm.weights_.dtype == np.float64
    hidden = rbm.transform(X)
    assert hidden.shape == (60, 9) and np.all((hidden > 0) & (hidden < 1))
    assert rbm.decode(hidden).shape == (60, 6)
    assert rbm.decode(hidden[0]).shape == (6,)
    # A visible unit's reconstruction depends only on the hidden units of its part.
    h = hidden[:1].copy()
    h2 = h.copy()
    h2[0, 6:] = 1.0 - h2[0, 6:]  # change part 2's hidden units only
    diff = rbm.decode(h2) - rbm.decode(h)
    assert np.all(diff[0, :4] == 0.0) and np.any(diff[0, 4:] != 0.0)


def test_training_lowers_reconstruction_error():
    X = _toy_data(n_frames=80)
    rbm = GaussianBernoulliRBM(n_hidden=12, n_epochs=300, learning_rate=1e-2, random_state=1).fit(X)
    error = rbm.reconstruction_error_
    assert error[-20:].mean() < 0.6 * error[:5].mean()
    # The deterministic up-down pass reconstructs the data better than its mean does.
    assert np.mean((rbm.decode(rbm.transform(X)) - X) ** 2) < 0.5 * np.mean(X**2)


def test_same_seed_identical_different_seed_different():
    X = _toy_data()
    kwargs = dict(n_hidden=8, n_epochs=25, learning_rate=5e-3)
    a = GaussianBernoulliRBM(random_state=7, **kwargs).fit(X)
    b = GaussianBernoulliRBM(random_state=7, **kwargs).fit(X)
    c = GaussianBernoulliRBM(random_state=8, **kwargs).fit(X)
    for name in ("weights_", "visible_bias_", "hidden_bias_", "reconstruction_error_"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name  # bitwise
    assert not np.array_equal(a.weights_, c.weights_)
    assert not np.array_equal(a.hidden_bias_, c.hidden_bias_)


def test_partial_last_minibatch_and_batch_larger_than_data():
    X = _toy_data(n_frames=23)
    rbm = GaussianBernoulliRBM(n_hidden=5, n_epochs=5, batch_size=10, random_state=0).fit(X)
    assert np.all(np.isfinite(rbm.weights_))
    rbm = GaussianBernoulliRBM(n_hidden=5, n_epochs=5, batch_size=100, random_state=0).fit(X)
    assert np.all(np.isfinite(rbm.weights_))


def test_cd_k_greater_than_one_runs():
    X = _toy_data()
    rbm = GaussianBernoulliRBM(n_hidden=6, n_epochs=10, cd_k=3, random_state=0).fit(X)
    assert np.all(np.isfinite(rbm.weights_)) and rbm.reconstruction_error_.shape == (10,)


# ----------------------------------------------------------------------------- gradient check


@pytest.mark.parametrize("masked", [False, True])
def test_cd_step_is_the_free_energy_difference_gradient(masked):
    rng = np.random.default_rng(3)
    nv, nh, nb = 3, 2, 4
    mask = np.array([[1, 0], [1, 1], [0, 1]], bool) if masked else np.ones((nv, nh), bool)
    W = rng.normal(size=(nv, nh)) * mask
    b, c = rng.normal(size=nv), rng.normal(size=nh)
    v0 = rng.normal(size=(nb, nv))
    uniforms = rng.random((1, nb, nh))

    Wa = _augment(W, b, c)
    slot = RBMMinibatch.alone(v0, uniforms)
    slot.phases(Wa)
    v1 = slot.v1[:, :nv].copy()

    # The reconstruction is the Gaussian mean b + W h of the binary hidden sample.
    h0 = 1.0 / (1.0 + np.exp(-(v0 @ W + c)))
    sample = (uniforms[0] < h0).astype(float)
    np.testing.assert_allclose(v1, b + sample @ W.T, rtol=0, atol=1e-12)

    # One update with lr 1, no momentum, no decay: the parameter change is the gradient.
    before = Wa.copy()
    RBMUpdater(Wa, _grad_mask(mask), 1.0, 0.0, 0.0)(slot)
    step = Wa - before
    gW, gb, gc = step[:nv, :nh], step[:nv, nh], step[nv, :nh]
    assert step[nv, nh] == 0.0

    def objective(W_, b_, c_):  # minibatch mean of F(v0) - F(v1), v1 fixed
        return np.mean(_free_energy(v0, W_, b_, c_) - _free_energy(v1, W_, b_, c_))

    eps = 1e-6

    def numeric(array, index):
        plus, minus = [x.copy() for x in (W, b, c)], [x.copy() for x in (W, b, c)]
        plus[array][index] += eps
        minus[array][index] -= eps
        return -(objective(*plus) - objective(*minus)) / (2 * eps)

    for i in range(nv):
        for j in range(nh):
            expected = numeric(0, (i, j)) if mask[i, j] else 0.0
            assert gW[i, j] == pytest.approx(expected, abs=1e-7), (i, j)
        assert gb[i] == pytest.approx(numeric(1, i), abs=1e-7)
    for j in range(nh):
        assert gc[j] == pytest.approx(numeric(2, j), abs=1e-7)


def test_update_applies_momentum_and_decay_on_weights_only():
    rng = np.random.default_rng(0)
    nv, nh, nb = 3, 2, 5
    W, b, c = rng.normal(size=(nv, nh)), rng.normal(size=nv), rng.normal(size=nh)
    v0 = rng.normal(size=(nb, nv))
    slot = RBMMinibatch.alone(v0, rng.random((1, nb, nh)))
    Wa = _augment(W, b, c)
    slot.phases(Wa)
    gradient = (slot.sv.T @ slot.sh) / nb
    lr, mom, wd = 0.1, 0.5, 0.01
    update = RBMUpdater(Wa, _grad_mask(np.ones((nv, nh), bool)), lr, mom, wd)
    previous = rng.normal(size=Wa.shape)
    previous[nv, nh] = 0.0
    update.velocity[...] = previous
    before = Wa.copy()
    update(slot)
    decay = np.zeros_like(Wa)
    decay[:nv, :nh] = wd * before[:nv, :nh]
    expected_velocity = mom * previous + lr * (gradient - decay)
    np.testing.assert_allclose(update.velocity, expected_velocity, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Wa, before + expected_velocity, rtol=1e-12, atol=1e-14)


def test_logistic_matches_expit():
    from scipy.special import expit

    x = np.linspace(-50, 50, 1001)
    np.testing.assert_allclose(logistic_(x.copy()), expit(x), rtol=0, atol=5e-16)
    np.testing.assert_allclose(logistic_(x.copy(), -1.0), -expit(x), rtol=0, atol=5e-16)


# ----------------------------------------------------------------------------- guard, API


def test_divergence_guard_names_the_epoch():
    X = _toy_data()
    rbm = GaussianBernoulliRBM(n_hidden=6, n_epochs=50, learning_rate=1e6, random_state=0)
    with pytest.raises(TrainingDivergedError, match=r"^RBM diverged at epoch \d+") as info:
        rbm.fit(X)
    assert isinstance(info.value, ValueError)
    epoch = int(re.search(r"epoch (\d+)", str(info.value)).group(1))
    assert 1 <= epoch <= 50


def test_divergence_guard_max_error_reports_first_epoch():
    X = _toy_data()
    rbm = GaussianBernoulliRBM(n_hidden=6, n_epochs=5, max_error=1e-9, random_state=0)
    with pytest.raises(TrainingDivergedError, match=r"RBM diverged at epoch 1 of 5: reconstruction error"):
        rbm.fit(X)


def test_get_params_clone_and_from_arrays_roundtrip():
    X = _toy_data()
    mask = block_mask(np.array([0, 0, 0, 1, 1, 1]), 2)
    rbm = GaussianBernoulliRBM(n_hidden=4, mask=mask, n_epochs=10, random_state=0)
    params = rbm.get_params()
    assert params["n_hidden"] == 4 and params["learning_rate"] == 1e-3 and params["cd_k"] == 1
    assert clone(rbm).get_params()["n_epochs"] == 10
    rbm.fit(X)
    again = GaussianBernoulliRBM.from_arrays(rbm.weights_, rbm.visible_bias_, rbm.hidden_bias_, rbm.mask_)
    np.testing.assert_array_equal(again.transform(X), rbm.transform(X))
    np.testing.assert_array_equal(again.decode(rbm.transform(X)), rbm.decode(rbm.transform(X)))
    np.testing.assert_array_equal(again.mask_, mask)
    np.testing.assert_allclose(again.free_energy(X), _free_energy(X, rbm.weights_, rbm.visible_bias_, rbm.hidden_bias_))


def test_float32_training_is_the_float64_training_rounded():
    """Single precision follows the same random stream: the two fits differ by rounding only.

    At 20 epochs the weights agree to 1e-5 (float32's resolution is 1e-7 a step), while
    a float32 loop that drew its own float32 uniforms would differ by the samples'
    order of magnitude (0.01). The fitted attributes are float64 either way, the
    structure (the mask's zeros) exact.
    """
    X = _toy_data()
    mask = np.ones((6, 8), bool)
    mask[:3, 4:] = mask[3:, :4] = False
    kwargs = dict(n_hidden=8, n_epochs=20, learning_rate=5e-3, mask=mask, random_state=3)
    double = GaussianBernoulliRBM(**kwargs).fit(X)
    single = GaussianBernoulliRBM(precision="float32", **kwargs).fit(X)
    assert_rounding_apart(single, double, ("weights_", "visible_bias_", "hidden_bias_"))
    assert np.all(single.weights_[~mask] == 0.0)
    again = GaussianBernoulliRBM(precision="float32", **kwargs).fit(X)
    assert np.array_equal(single.weights_, again.weights_)  # and it is as reproducible


def test_rejects_an_unknown_precision():
    with pytest.raises(ValueError, match=re.escape("precision must be one of ('float64', 'float32'), got 'float16'")):
        GaussianBernoulliRBM(n_hidden=3, precision="float16").fit(_toy_data())


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        GaussianBernoulliRBM(n_hidden=3, mask=np.ones((2, 3), bool)).fit(_toy_data())
    with pytest.raises(ValueError):
        GaussianBernoulliRBM().fit(np.full((5, 3), np.nan))
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        GaussianBernoulliRBM().transform(np.zeros((2, 3)))


def test_verbose_shows_progress_on_stderr(capsys):
    GaussianBernoulliRBM(n_hidden=4, n_epochs=3, verbose=True, random_state=0).fit(_toy_data())
    captured = capsys.readouterr()
    assert "RBM" in captured.err and "error" in captured.err
    assert captured.out == ""


# ----------------------------------------------------------------------------- real data


def test_real_walk_rbm_reconstructs_the_walk(cmu_root):
    from tdbn.motion.dataset import build_dataset

    clip = dict(name="walk", asf="subjects/02/02.asf", amc="subjects/02/02_01.amc", start=0, stop=None, sha256=None)
    data = build_dataset(cmu_root, [clip], {"scheme": "none"}, 20, fps=40.0)
    X, part = data.normalized, data.part
    assert X.shape == (115, 56)
    mask = block_mask(part, 30)
    rbm = GaussianBernoulliRBM(mask=mask, random_state=0).fit(X)  # the thesis's 1000 epochs
    assert np.all(rbm.weights_[~mask] == 0.0)
    error = rbm.reconstruction_error_
    assert error[-1] < 0.5 * error[0]
    # Deterministic encode/decode keeps the pose: well under the data's unit variance.
    recon = rbm.decode(rbm.transform(X))
    assert np.mean((recon - X) ** 2) < 0.15


# ----------------------------------------------------------------------------- visible std


def test_visible_std_conditionals_are_those_of_the_energy():
    """With visible std sigma the free energy is -log sum_h exp(-E(v, h)) of the sigma energy (all 2^H
    states enumerated here), p(h | v) its logistic, and the decoding the mean of p(v | h)."""
    rng = np.random.default_rng(4)
    nv, nh = 3, 4
    W, b, c = rng.normal(size=(nv, nh)), rng.normal(size=nv), rng.normal(size=nh)
    sigma = np.array([0.3, 0.7, 1.9])
    rbm = GaussianBernoulliRBM.from_arrays(W, b, c, visible_std=sigma)
    v = rng.normal(size=(5, nv))
    states = np.array([[(k >> j) & 1 for j in range(nh)] for k in range(2**nh)], float)  # (16, nh)
    energy = (np.sum((v[:, None] - b) ** 2 / (2 * sigma**2), axis=-1) - states @ c
              - np.einsum("ti,ij,kj->tk", v / sigma, W, states))
    np.testing.assert_allclose(rbm.free_energy(v), -np.logaddexp.reduce(-energy, axis=1), rtol=1e-12)
    np.testing.assert_allclose(rbm.transform(v), 1 / (1 + np.exp(-(c + (v / sigma) @ W))), rtol=1e-12)
    h = rng.random((2, nh))
    np.testing.assert_allclose(rbm.decode(h), b + sigma * (h @ W.T), rtol=1e-12)


def test_visible_std_trains_the_unit_variance_rbm_on_the_scaled_data():
    """The same draws and updates as the unit-variance training of X / sigma, its visible bias times sigma."""
    X = _toy_data()
    sigma = 0.4
    params = dict(n_hidden=5, n_epochs=20, random_state=3)
    scaled = GaussianBernoulliRBM(visible_std=sigma, **params).fit(X)
    unit = GaussianBernoulliRBM(**params).fit(X / sigma)
    np.testing.assert_array_equal(scaled.weights_, unit.weights_)
    np.testing.assert_array_equal(scaled.hidden_bias_, unit.hidden_bias_)
    np.testing.assert_array_equal(scaled.visible_bias_, unit.visible_bias_ * sigma)
    np.testing.assert_array_equal(scaled.visible_std_, np.full(X.shape[1], sigma))
    # the reconstruction error is in the data's units: sigma^2 times the scaled data's (float rounding apart)
    np.testing.assert_allclose(scaled.reconstruction_error_, unit.reconstruction_error_ * sigma**2, rtol=1e-12)
    # and the round trip of the sharper Gaussian is closer to the data than unit variance's
    rt = scaled.decode(scaled.transform(X))
    rt_unit = GaussianBernoulliRBM(n_hidden=5, n_epochs=20, random_state=3).fit(X)
    assert np.mean((rt - X) ** 2) < np.mean((rt_unit.decode(rt_unit.transform(X)) - X) ** 2)


def test_visible_std_rejects_non_positive():
    with pytest.raises(ValueError, match="visible_std must be finite and > 0"):
        GaussianBernoulliRBM(n_hidden=2, n_epochs=1, visible_std=0.0).fit(_toy_data())


# ------------------------------------------------------------- persistent CD and sparsity


def test_sparsity_step_moves_the_hidden_biases_by_the_running_activation():
    rng = np.random.default_rng(3)
    nv, nh, nb = 3, 4, 5
    Wa = _augment(rng.normal(size=(nv, nh)), rng.normal(size=nv), rng.normal(size=nh))
    slots = [RBMMinibatch.alone(rng.normal(size=(nb, nv)), rng.random((1, nb, nh))) for _ in range(2)]
    lr, cost, target = 0.1, 0.5, 0.05
    plain = RBMUpdater(Wa.copy(), _grad_mask(np.ones((nv, nh), bool)), lr, 0.0, 0.0)
    sparse = RBMUpdater(Wa.copy(), _grad_mask(np.ones((nv, nh), bool)), lr, 0.0, 0.0, target, cost)
    q = None
    for slot in slots:
        slot.phases(plain.Wa)
        before = plain.Wa.copy()
        plain(slot)
        step = plain.Wa - before
        slot.phases(sparse.Wa)
        before = sparse.Wa.copy()
        sparse(slot)
        mean = slot.h0[:, :nh].mean(axis=0)
        q = mean if q is None else 0.9 * q + 0.1 * mean
        expected = step.copy()
        expected[nv, :nh] += lr * cost * (target - q)
        np.testing.assert_allclose(sparse.Wa - before, expected, rtol=1e-10, atol=1e-12)
        plain.Wa[...] = sparse.Wa  # the next slot starts both from the same parameters


def test_sparsity_pulls_the_mean_activation_to_its_target():
    X = _toy_data(n_frames=80)
    kwargs = dict(n_hidden=12, n_epochs=200, learning_rate=1e-2, random_state=1)
    free = GaussianBernoulliRBM(**kwargs).fit(X)
    sparse = GaussianBernoulliRBM(sparsity_target=0.05, sparsity_cost=1.0, **kwargs).fit(X)
    assert abs(sparse.transform(X).mean() - 0.05) < 0.5 * abs(free.transform(X).mean() - 0.05)


def test_persistent_cd_records_the_mean_field_round_trip_error():
    X = _toy_data(n_frames=47)  # a short last minibatch
    rbm = GaussianBernoulliRBM(n_hidden=8, n_epochs=40, learning_rate=5e-3, persistent=True, visible_std=0.5,
                               random_state=2).fit(X)
    round_trip = rbm.decode(rbm.transform(X))
    assert rbm.reconstruction_error_[-1] == pytest.approx(np.mean((round_trip - X) ** 2), rel=1e-9)
    cd = GaussianBernoulliRBM(n_hidden=8, n_epochs=40, learning_rate=5e-3, visible_std=0.5, random_state=2).fit(X)
    assert not np.allclose(rbm.weights_, cd.weights_)  # the negative phase is the chains', not the data's


def test_persistent_cd_is_reproducible_and_learns():
    X = _toy_data(n_frames=80)
    kwargs = dict(n_hidden=12, n_epochs=300, learning_rate=1e-2, persistent=True)
    a = GaussianBernoulliRBM(random_state=4, **kwargs).fit(X)
    b = GaussianBernoulliRBM(random_state=4, **kwargs).fit(X)
    assert np.array_equal(a.weights_, b.weights_)
    assert a.reconstruction_error_[-20:].mean() < 0.6 * a.reconstruction_error_[:5].mean()


@pytest.mark.parametrize("params", [{"sparsity_target": 0.0}, {"sparsity_target": 1.5}, {"sparsity_cost": -1.0},
                                    {"sparsity_cost": "a lot"}])
def test_rejects_bad_sparsity(params):
    with pytest.raises(ValueError, match="sparsity"):
        GaussianBernoulliRBM(n_hidden=3, n_epochs=1, **params).fit(_toy_data(n_frames=10))
