"""Gauss-Newton identifiability (`gauss_newton_uncertainty`) against exact results of linear
least squares: the sandwich formula, Monte Carlo scatter, correlated residuals, sloppy and
null directions, and the delta method."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxbearing as jb


def _linear(design, data):
    design = jnp.asarray(design)
    data = jnp.asarray(data)
    return lambda u: design @ u - data


def _identity(u):
    return u


def _fit(design, data):
    return np.linalg.lstsq(design, data, rcond=None)[0]


def test_sandwich_equals_the_hc2_formula_for_linear_least_squares():
    rng = np.random.default_rng(0)
    design = rng.normal(size=(200, 3))
    data = design @ np.array([1.0, -2.0, 0.5]) + rng.normal(size=200) * (
        1 + np.abs(design[:, 0]))
    u = _fit(design, data)
    res = jb.gauss_newton_uncertainty(_linear(design, data), u, ("a", "b", "c"),
                                      (False,) * 3, to_x=_identity, lag=0)
    e = design @ u - data
    a_inv = np.linalg.inv(design.T @ design)
    h = np.diag(design @ a_inv @ design.T)
    white = a_inv @ (design.T * e**2 / (1 - h)) @ design @ a_inv  # MacKinnon-White HC2
    np.testing.assert_allclose(res.covariance, white, rtol=1e-10)
    np.testing.assert_allclose(res.information, design.T @ design, rtol=1e-12)
    for i, n in enumerate("abc"):
        assert res.standard_error[n] == pytest.approx(math.sqrt(white[i, i]), rel=1e-10)
        assert res.relative_standard_error[n] == pytest.approx(
            math.sqrt(white[i, i]) / abs(u[i]), rel=1e-10)
    assert res.loss == pytest.approx(float(e @ e), rel=1e-12)
    assert res.sloppy == []


def test_predicted_spread_matches_monte_carlo_scatter():
    # 400 noise draws: the scatter of the estimates against the predicted standard
    # errors. Independent residuals (lag 0) and residuals correlated over three
    # neighbours (moving average), where only the Newey-West lag window predicts right.
    rng = np.random.default_rng(1)
    n = 300
    t = np.linspace(0, 1, n)
    design = np.stack([np.ones(n), np.sin(3 * t), t**2], axis=1)
    truth = np.array([0.3, 1.0, -0.7])
    for correlated in (False, True):
        estimates, predicted, predicted_white = [], [], []
        for _ in range(400):
            eta = rng.normal(size=n + 2)
            noise = (eta[:-2] + eta[1:-1] + eta[2:]) / math.sqrt(3) if correlated \
                else eta[:n]
            data = design @ truth + 0.1 * noise
            u = _fit(design, data)
            estimates.append(u)
            fn = _linear(design, data)
            predicted.append(list(jb.gauss_newton_uncertainty(
                fn, u, "abc", (False,) * 3, to_x=_identity,
                lag=None if correlated else 0).standard_error.values()))
            if correlated:
                predicted_white.append(list(jb.gauss_newton_uncertainty(
                    fn, u, "abc", (False,) * 3, to_x=_identity,
                    lag=0).standard_error.values()))
        # The predicted spread of many fits is the root mean square of their predicted
        # errors (a median would run low: one draw's error estimate is skewed).
        ratio = np.std(estimates, axis=0) / _rms(predicted)
        if not correlated:
            np.testing.assert_allclose(ratio, 1.0, atol=0.1)
        else:
            # Newey-West from fitted residuals runs low for smooth columns (the fit
            # removes the residuals' slow part), a known small-sample bias; well inside
            # the factor 2 identification asks for.
            assert np.all((ratio > 0.9) & (ratio < 1.35)), ratio
            # Ignoring the correlation underestimates the spread by about sqrt(1 + 2 * 2/3
            # + 2 * 1/3) = 1.73 for smooth columns.
            white = np.std(estimates, axis=0) / _rms(predicted_white)
            assert np.all(white > 1.4), white


def _rms(values):
    return np.sqrt(np.mean(np.square(values), axis=0))


def test_high_leverage_residuals_get_their_scatter_back():
    # 100 weak residuals (a "spectrum", one series) and 3 strong ones (the features)
    # that the fit nearly zeroes (leverage 0.99): without the HC2 correction the
    # predicted errors were 7-9 times too small.
    rng = np.random.default_rng(0)
    design = np.vstack([0.05 * rng.normal(size=(100, 3)), 5.0 * np.eye(3)])
    h = np.diag(design @ np.linalg.inv(design.T @ design) @ design.T)
    assert np.all(h[-3:] > 0.98)
    estimates, predicted = [], []
    for _ in range(300):
        data = design @ np.ones(3) + rng.normal(size=design.shape[0])
        u = _fit(design, data)
        estimates.append(u)
        predicted.append(list(jb.gauss_newton_uncertainty(
            _linear(design, data), u, "abc", (False,) * 3, to_x=_identity,
            n_series=100).standard_error.values()))
    ratio = np.std(estimates, axis=0) / _rms(predicted)
    assert np.all((ratio > 0.75) & (ratio < 1.25)), ratio  # measured 0.88, 0.90, 1.04


def test_points_at_the_bounds_are_flagged():
    design = np.eye(2).repeat(5, axis=0)
    data = np.ones(10)
    res = jb.gauss_newton_uncertainty(_linear(design, data), np.array([0.0, 1.0]),
                                      ("a", "b"), (False, False), to_x=_identity,
                                      bounds=([0.0, -5.0], [2.0, 1.0]))
    assert res.at_bound == {"a": "lower", "b": "upper"}
    # Not a minimum in a: one Gauss-Newton step would save the whole loss (5 of 5).
    assert res.decrement == pytest.approx(5.0, rel=1e-12)
    assert res.loss == pytest.approx(5.0, rel=1e-12)
    assert "a (lower)" in res.summary()
    # A descent that points out of the box cannot be taken: data -1 pull a (at its lower
    # bound) out of the box, so only b's inward step counts: 20 of the loss of 25.
    res = jb.gauss_newton_uncertainty(_linear(design, -data), np.array([0.0, 1.0]),
                                      ("a", "b"), (False, False), to_x=_identity,
                                      bounds=([0.0, -5.0], [2.0, 1.0]))
    assert res.at_bound["a"] == "lower" and res.loss == pytest.approx(25.0, rel=1e-12)
    assert res.decrement == pytest.approx(20.0, rel=1e-12)


def test_sloppy_and_null_directions_are_named():
    rng = np.random.default_rng(2)
    base = rng.normal(size=(100, 1))
    other = rng.normal(size=(100, 1))
    # kb and c enter almost only through their sum (in log10): a sloppy difference.
    design = np.hstack([base + 1e-4 * other, base - 1e-4 * other, rng.normal(size=(100, 1))])
    data = design @ np.array([1.0, 1.0, 2.0]) + 0.1 * rng.normal(size=100)
    u = _fit(design, data)
    res = jb.gauss_newton_uncertainty(_linear(design, data), u, ("kb", "c", "kr"),
                                      (True, True, False), to_x=lambda v: jnp.where(
                                          jnp.array([True, True, False]), 10.0**v, v))
    assert len(res.sloppy) == 1
    assert "log10 kb" in res.sloppy[0] and "log10 c" in res.sloppy[0]
    assert "- 1.00" in res.sloppy[0] or "-1.00" in res.sloppy[0]
    assert res.standard_error["kb"] > 10 and res.standard_error["c"] > 10
    assert res.standard_error["kr"] < 0.05
    # An exactly collinear pair: no finite standard error, and JSON gets null.
    design[:, 1] = design[:, 0]
    u = _fit(design, data)
    res = jb.gauss_newton_uncertainty(_linear(design, data), u, ("kb", "c", "kr"),
                                      (False,) * 3, to_x=_identity)
    assert math.isinf(res.standard_error["kb"]) and math.isinf(res.standard_error["c"])
    assert math.isfinite(res.standard_error["kr"])
    assert "unconstrained" in res.sloppy[0]
    assert res.to_dict()["standard_error"]["kb"] is None


def test_delta_method_for_derived_quantities():
    rng = np.random.default_rng(3)
    design = rng.normal(size=(80, 2))
    data = design @ np.array([2.0, 3.0]) + 0.2 * rng.normal(size=80)
    u = _fit(design, data)
    res = jb.gauss_newton_uncertainty(
        _linear(design, data), u, ("a", "b"), (False, False), to_x=_identity, lag=0,
        derived={"sum": lambda x: x[0] + x[1], "product": lambda x: x[0] * x[1]})
    cov = res.covariance
    assert res.derived["sum"]["value"] == pytest.approx(u[0] + u[1], rel=1e-12)
    assert res.derived["sum"]["standard_error"] == pytest.approx(
        math.sqrt(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1]), rel=1e-10)
    grad = np.array([u[1], u[0]])
    assert res.derived["product"]["standard_error"] == pytest.approx(
        math.sqrt(grad @ cov @ grad), rel=1e-10)


def test_log_coordinates_give_relative_errors():
    # y = A * exp(-t / tau) with log10 coordinates for both: the relative standard error
    # is ln(10) times the standard error in decades.
    t = np.linspace(0, 3, 120)
    rng = np.random.default_rng(4)
    data = 2.0 * np.exp(-t / 0.8) + 0.01 * rng.normal(size=t.size)

    def residuals(u):
        amp, tau = 10.0 ** u[0], 10.0 ** u[1]
        return amp * jnp.exp(-jnp.asarray(t) / tau) - jnp.asarray(data)

    u = jnp.log10(jnp.array([2.0, 0.8]))
    res = jb.gauss_newton_uncertainty(residuals, u, ("amp", "tau"), (True, True),
                                      to_x=lambda v: 10.0**v, lag=0)
    for n in ("amp", "tau"):
        assert res.relative_standard_error[n] == pytest.approx(
            math.log(10) * res.standard_error[n], rel=1e-12)
        lo, hi = res.interval_95[n]
        assert lo < res.estimate[n] < hi
        assert hi / res.estimate[n] == pytest.approx(10 ** (1.96 * res.standard_error[n]))
    assert res.relative_standard_error["amp"] < 0.01  # 1 % noise on 120 points


def test_non_finite_residuals_are_an_error():
    with pytest.raises(ValueError, match="not finite"):
        jb.gauss_newton_uncertainty(lambda u: u * jnp.nan, jnp.ones(2), ("a", "b"),
                                    (False, False), to_x=_identity)


def test_summary_names_every_parameter():
    design = np.eye(3)[:, :2].repeat(10, axis=0)
    data = np.arange(30.0) / 30
    u = _fit(design, data)
    text = jb.gauss_newton_uncertainty(_linear(design, data), u, ("kr", "cr"),
                                       (False, False), to_x=_identity).summary()
    assert "kr" in text and "cr" in text

