"""Tests of tdbn.models.visible_crbm: the CRBM on the angles (the baseline), and the
Generator driving it through the same interface as the TDBN."""

from __future__ import annotations

import numpy as np
import pytest

from rounding import assert_rounding_apart
from tdbn.models.generator import Generator
from tdbn.models.visible_crbm import VisibleCRBM

D, K, ORDER = 6, 3, 2


def _data(seed=0, T=40):
    rng = np.random.default_rng(seed)
    visible = np.cumsum(rng.normal(0, 0.3, size=(T, D)), axis=0)
    visible = (visible - visible.mean(0)) / visible.std(0)
    sequence = np.repeat([0, 1], T // 2)
    return visible, sequence


def _objective(theta, v0, h0, v1, past):
    """mean over windows of E(v0, h0 | past) - F(v1 | past), written out from the textbook."""
    W, A, B, a, c = theta
    dyn_v, dyn_h = past @ A + a, past @ B + c
    energy = 0.5 * np.sum((v0 - dyn_v) ** 2, 1) - np.sum(h0 * dyn_h, 1) - np.sum((v0 @ W) * h0, 1)
    free = 0.5 * np.sum((v1 - dyn_v) ** 2, 1) - np.logaddexp(0.0, v1 @ W + dyn_h).sum(1)
    return float(np.mean(energy - free))


def test_one_clamped_step_follows_the_cd_gradient():
    """One epoch, one minibatch of every window, clamped (no sampling): the parameter change over
    the learning rate equals minus the gradient of E(v0, control) - F(v1) with v1 held fixed."""
    visible, sequence = _data()
    control = np.random.default_rng(1).random((len(visible), K))
    lr = 1e-3
    model = VisibleCRBM(n_hidden=K, order=ORDER, learning_rate=lr, momentum=0.0, weight_decay=0.0,
                        batch_size=10_000, n_epochs=1, random_state=7).fit(visible, sequence, control)
    rng = np.random.default_rng(7)  # the model's initialisation, drawn in its documented order
    theta = [rng.normal(0, 0.01, (D, K)), rng.normal(0, 0.01, (ORDER * D, D)),
             rng.normal(0, 0.01, (ORDER * D, K)), np.zeros(D), np.zeros(K)]
    windows = np.flatnonzero((np.arange(len(visible)) % 20) >= ORDER)
    past = np.concatenate([visible[windows - k - 1] for k in range(ORDER)], axis=1)
    v0, h0 = visible[windows], control[windows]
    v1 = past @ theta[1] + theta[3] + h0 @ theta[0].T
    after = [model.weights_, model.autoregressive_.reshape(ORDER * D, D),
             model.past_to_hidden_.reshape(ORDER * D, K), model.visible_bias_, model.hidden_bias_]
    eps = 1e-6
    for index, (start, end) in enumerate(zip(theta, after)):
        numeric = np.zeros_like(start)
        for flat in range(start.size):
            plus = [t.copy() for t in theta]
            minus = [t.copy() for t in theta]
            plus[index].flat[flat] += eps
            minus[index].flat[flat] -= eps
            numeric.flat[flat] = (_objective(plus, v0, h0, v1, past) - _objective(minus, v0, h0, v1, past)) / (2 * eps)
        np.testing.assert_allclose((end - start) / lr, -numeric, rtol=1e-4, atol=1e-7)


def test_training_predicts_the_next_frame_better_than_the_past():
    visible, sequence = _data(T=200)
    sequence = np.repeat([0, 1], 100)
    model = VisibleCRBM(n_hidden=4, order=ORDER, learning_rate=0.01, n_epochs=60, random_state=0)
    model.fit(visible, sequence)
    assert model.reconstruction_error_[-1] < 0.5 * model.reconstruction_error_[0]
    rebuilt = VisibleCRBM.from_arrays(model.autoregressive_, model.past_to_hidden_, model.weights_,
                                      model.visible_bias_, model.hidden_bias_)
    past = np.stack([visible[10 - np.arange(1, ORDER + 1)]])
    np.testing.assert_array_equal(rebuilt.dynamic_bias(past), model.dynamic_bias(past))
    np.testing.assert_array_equal(rebuilt.top_probability(visible[:1], past=past),
                                  model.top_probability(visible[:1], past=past))


@pytest.mark.parametrize("clamped", [False, True])
def test_float32_training_is_the_float64_training_rounded(clamped):
    """crbm.precision reaches the baseline too: the same draws, rounding apart, float64 attributes."""
    visible, sequence = _data(T=60)
    control = np.repeat(np.eye(K)[[0, 1]], 30, axis=0) if clamped else None
    kwargs = dict(n_hidden=K, order=ORDER, learning_rate=0.01, n_epochs=10, random_state=2)
    double = VisibleCRBM(**kwargs).fit(visible, sequence, control)
    single = VisibleCRBM(**kwargs, precision="float32").fit(visible, sequence, control)
    assert_rounding_apart(single, double, ("autoregressive_", "past_to_hidden_", "weights_", "visible_bias_", "hidden_bias_"))
    with pytest.raises(ValueError, match="precision must be one of"):
        VisibleCRBM(**{**kwargs, "precision": "float16"}).fit(visible, sequence, control)


def test_generator_runs_the_visible_crbm_on_angles():
    visible, sequence = _data(T=200)
    sequence = np.repeat([0, 1], 100)
    control = np.tile([1.0, 0.0, 0.0, 0.0], (200, 1))
    model = VisibleCRBM(n_hidden=4, order=ORDER, n_epochs=5, random_state=0).fit(visible, sequence, control)
    past = np.stack([visible[ORDER - 1 :: -1][:ORDER]] * 3)
    mean = 1.5 * np.ones(D)
    std = 2.0 * np.ones(D)
    schedule = np.tile(control[0], (30, 1))
    hidden, angles = Generator(None, model, past, normalizer=(mean, std)).run(30, schedule)
    assert hidden.shape == (3, 30, D) and angles.shape == (3, 30, D)
    np.testing.assert_allclose(angles, hidden * std + mean)
    # mean field: the first frame is the conditional mean given the past and the control
    expected = model.visible_probability(control[:1], model.dynamic_bias(past[:1]))
    np.testing.assert_allclose(hidden[0, 0], expected[0])
    # stochastic: Gaussian samples of unit variance around it, differing between runs
    sampled, _ = Generator(None, model, past, mode="stochastic", random_state=0).run(30, schedule)
    assert not np.allclose(sampled[0], sampled[1])
    free, _ = Generator(None, model, past, gibbs_iterations=2).run(5)
    assert np.isfinite(free).all()
    # float32: the same conditionals in single precision, free and clamped
    for top in (schedule, None):
        single, _ = Generator(None, model, past, gibbs_iterations=2, precision="float32").run(5, top)
        double, _ = Generator(None, model, past, gibbs_iterations=2).run(5, top)
        assert not np.array_equal(single, double)
        np.testing.assert_allclose(single, double, rtol=1e-5, atol=1e-5)


def test_bad_input_is_rejected():
    visible, sequence = _data()
    bad = visible.copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        VisibleCRBM(n_epochs=1).fit(bad, sequence)
    with pytest.raises(ValueError, match="control must have shape"):
        VisibleCRBM(n_hidden=2, n_epochs=1).fit(visible, sequence, np.zeros((len(visible), 3)))
