"""The one check of the float32 trainings' tests: a float32 fit is the float64 fit rounded."""

from __future__ import annotations

import numpy as np


def assert_rounding_apart(single, double, names, tolerance=1e-5):
    """``single`` (precision float32) and ``double`` (float64), fitted on the same data and seed:
    each attribute of ``names`` is float64 in both and differs, but by less than ``tolerance``
    (it ran in float32, on the same draws); their reconstruction errors agree to 1e-4."""
    for name in names:
        assert getattr(single, name).dtype == np.float64, name
        difference = np.abs(getattr(single, name) - getattr(double, name)).max()
        assert 0 < difference < tolerance, (name, difference)
    np.testing.assert_allclose(single.reconstruction_error_, double.reconstruction_error_, rtol=1e-4)
