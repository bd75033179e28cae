"""The monotone interpolant against SciPy's PCHIP, its inverse and its gradient, and the
physics-linked indicator built on it."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

import jaxbearing as jb


def test_equals_scipy_pchip_on_monotone_data():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0, 3, 15))
    y = np.cumsum(rng.exponential(1.0, 15))
    f = jb.MonotoneInterpolant.fit(x, y)
    xq = np.linspace(x[0], x[-1], 2001)
    assert np.max(np.abs(np.asarray(f(xq)) - PchipInterpolator(x, y)(xq))) < 1e-12
    # Beyond the knots: linear with the end slopes, still increasing.
    assert float(f(x[-1] + 1.0)) == pytest.approx(y[-1] + float(f.slope[-1]), rel=1e-12)


def test_isotonic_is_the_pooled_least_squares_fit():
    assert np.array_equal(jb.isotonic([1.0, 3.0, 2.0, 4.0, 3.5, 5.0]),
                          [1.0, 2.5, 2.5, 3.75, 3.75, 5.0])
    y = np.random.default_rng(2).normal(size=50).cumsum()
    fit = jb.isotonic(y)
    assert np.all(np.diff(fit) >= 0)
    assert fit.mean() == pytest.approx(y.mean(), abs=1e-12)  # pooling keeps the mean
    s = np.sort(y)
    assert np.array_equal(jb.isotonic(s), s)


def test_noisy_data_give_a_monotone_invertible_curve_with_exact_gradient():
    rng = np.random.default_rng(3)
    x = np.linspace(0, 2, 40)
    y = np.sqrt(x) + rng.normal(0, 0.05, 40)
    f = jb.MonotoneInterpolant.fit(x, y)
    grid = np.linspace(0, 2, 5001)
    assert np.all(np.diff(np.asarray(f(grid))) >= -1e-15)
    xs = np.array([0.3, 0.9, 1.7])
    assert np.allclose(f.inverse(f(xs)), xs, atol=1e-10)
    g = jax.grad(lambda v: f(v))(1.234)
    fd = (f(1.234 + 1e-6) - f(1.234 - 1e-6)) / 2e-6
    assert float(g) == pytest.approx(float(fd), rel=1e-6)
    with pytest.raises(ValueError, match="outside the fitted range"):
        f.inverse(float(f.y[-1]) + 1.0)


def test_until_peak_and_errors():
    x = np.linspace(0, 1, 11)
    y = np.sin(np.pi * x)  # rises to x = 0.5, then falls
    f = jb.MonotoneInterpolant.fit(x, y, until_peak=True)
    assert float(f.x[-1]) == pytest.approx(0.5) and float(f.y[-1]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="do not increase"):
        jb.MonotoneInterpolant.fit(x, -x)
    with pytest.raises(ValueError, match="strictly increasing"):
        jb.MonotoneInterpolant.fit(x[::-1], y)
    with pytest.raises(ValueError, match="NaN"):
        jb.MonotoneInterpolant.fit(x, np.where(x > 0.5, np.nan, y))


def _degradation(rms):
    lengths = np.linspace(0, 2e-3, rms.size)
    return jb.Degradation("outer", lengths, lengths / 30, lengths / 30, {"rms": rms}, None,
                          np.ones(rms.size, bool))


def test_physics_linked_indicator_calibration_inverse_and_extrapolation():
    rms = np.array([0.001, 0.1, 0.2, 0.28, 0.3, 0.29, 0.25])  # rises, then falls
    ind = jb.PhysicsLinkedIndicator.from_degradation(_degradation(rms))
    assert ind.failure_size == pytest.approx(4 / 6 * 2e-3)
    cal = ind.calibrated(5.0)
    assert float(cal(cal.failure_size)) == pytest.approx(5.0, rel=1e-12)
    assert float(cal(0.0)) == pytest.approx(np.sqrt(1 + (float(cal.gain) * 0.001) ** 2))
    a = np.array([0.2e-3, 0.5e-3, 1.1e-3])
    assert np.allclose(cal.size_at(cal(a)), a, rtol=1e-9)
    # Past the failure size: continuous, and rising.
    af = cal.failure_size
    assert float(cal(af * (1 + 1e-9))) == pytest.approx(5.0, rel=1e-6)
    assert float(cal(2 * af)) > 5.0
    shifted = cal.with_background(2.0)
    assert float(shifted(af)) == pytest.approx(np.sqrt(4 + 24), rel=1e-12)
    with pytest.raises(ValueError, match="exceed the background"):
        ind.calibrated(0.5)
    failed = _degradation(rms)
    failed = jb.Degradation("outer", failed.length, failed.depth, failed.effective_depth,
                            failed.features, None, np.array([1, 1, 0, 1, 1, 1, 1], bool))
    with pytest.raises(ValueError, match="failed"):
        jb.PhysicsLinkedIndicator.from_degradation(failed)


@pytest.mark.parametrize("offset, tol32", [(1.0, 3e-9), (30.0, 1e-8), (3000.0, 1e-6)])
def test_inverse_converges_on_every_level_in_float64_and_float32(offset, tol32):
    # Spall sizes in metres (1e-3) against an indicator of order 1-3000: the bisection's
    # old stopping rule (|residual| < 1e-15 in the indicator's units) was never met,
    # nor one over the interval's rise from the knots' absolute values once y / rise
    # passed about 64 (offset 30). Every level of a fine grid and every knot (a root at
    # an interval's end) must come back: float64 residuals within 16 eps of the largest
    # y (measured 7e-15, 1.4e-14, 9e-13); float32 sizes against float64's within
    # `tol32` m (measured 4.6e-10, 2.0e-9, 1.5e-7: float32's resolution of the level).
    x = np.linspace(0.0, 3e-3, 50)
    f = jb.MonotoneInterpolant.fit(x, offset + 3.0 * (x / 1e-3) ** 1.5)
    levels = np.concatenate([np.linspace(float(f.y[0]), float(f.y[-1]), 4001),
                             np.asarray(f.y)])
    xs = np.asarray(f.inverse(levels))
    eps = np.finfo(float).eps
    assert np.max(np.abs(np.asarray(f(xs)) - levels)) < 16 * eps * float(f.y[-1])
    np.testing.assert_allclose(xs[-50:], np.asarray(f.x), rtol=0, atol=1e-15)
    f32 = jb.MonotoneInterpolant(*(jnp.asarray(a, jnp.float32) for a in (f.x, f.y, f.slope)))
    inside = levels[(levels >= float(f32.y[0])) & (levels <= float(f32.y[-1]))]
    x32 = np.asarray(f32.inverse(inside))
    assert x32.dtype == np.float32
    assert np.max(np.abs(x32 - np.asarray(f.inverse(inside)))) < tol32
