"""Paris law: closed form, its m = 2 limit, the ODE under load profiles, the NLS fit, the
NUTS posterior and the RUL, against exact solutions and the tutorial's known truth."""

import json
import warnings

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference

import jaxbearing as jb


M, C, DSIGMA, A0 = 3.8, 1.5e-10, 75.0, 0.01


def house_formula(n, m, c, dsigma, a0, y=1.0):
    # tests/README: a(N) = [a0^{1-m/2} + (1-m/2) C (Y dsigma sqrt(pi))^m N]^{1/(1-m/2)}
    p = 1 - m / 2
    return (a0**p + p * c * (y * dsigma * np.sqrt(np.pi)) ** m * n) ** (1 / p)


def test_closed_form_matches_the_formula_and_its_inverse():
    n = np.linspace(0, 3000, 31)
    a = np.asarray(jb.paris_crack(n, M, C, DSIGMA, A0))
    np.testing.assert_allclose(a, house_formula(n, M, C, DSIGMA, A0), rtol=1e-12)
    eol = float(jb.paris_cycles_to(0.05, M, C, DSIGMA, A0))
    assert float(jb.paris_crack(eol, M, C, DSIGMA, A0)) == pytest.approx(0.05, rel=1e-10)
    # Past the finite-time blow-up (m > 2) the crack is infinite, not NaN.
    assert np.isinf(float(jb.paris_crack(1e9, M, C, DSIGMA, A0)))


def test_m_equal_two_limit_is_exponential_and_continuous():
    n = np.linspace(0, 5000, 11)
    k = 1e-9 * (DSIGMA * np.sqrt(np.pi)) ** 2
    exact = A0 * np.exp(k * n)
    np.testing.assert_allclose(np.asarray(jb.paris_crack(n, 2.0, 1e-9, DSIGMA, A0)), exact,
                               rtol=1e-12)
    for m in (2.0 - 1e-6, 2.0 + 1e-6):
        np.testing.assert_allclose(np.asarray(jb.paris_crack(n, m, 1e-9, DSIGMA, A0)), exact,
                                   rtol=1e-4)
    assert float(jb.paris_cycles_to(0.05, 2.0, 1e-9, DSIGMA, A0)) == pytest.approx(
        np.log(5) / k, rel=1e-12)


def test_closed_form_gradients_match_finite_differences():
    n = 1500.0
    g = jax.grad(lambda m, lc, a0: jb.paris_crack(n, m, jnp.exp(lc), DSIGMA, a0),
                 argnums=(0, 1, 2))(M, np.log(C), A0)
    fns = [lambda v: float(jb.paris_crack(n, v, C, DSIGMA, A0)),
           lambda v: float(jb.paris_crack(n, M, np.exp(v), DSIGMA, A0)),
           lambda v: float(jb.paris_crack(n, M, C, DSIGMA, v))]
    for grad, fn, x in zip(g, fns, (M, np.log(C), A0)):
        assert float(grad) == pytest.approx(central_difference(fn, x, 1e-6), rel=1e-6)


def test_ode_equals_closed_form_under_constant_and_step_load():
    n = jnp.linspace(0.0, 2500.0, 26)
    a, result = jb.paris_integrate(n, M, C, jb.PiecewiseLinear(0.0, DSIGMA), A0)
    assert result == diffrax.RESULTS.successful
    np.testing.assert_allclose(np.asarray(a), np.asarray(jb.paris_crack(n, M, C, DSIGMA, A0)),
                               rtol=1e-8)
    # Load 75 MPa up to 1000 cycles, then 90 MPa (a steep step): the exact solution is the
    # closed form in two stages.
    step = jb.PiecewiseLinear([1000.0, 1000.0 + 1e-9], [75.0, 90.0])
    a_step, _ = jb.paris_integrate(jnp.array([500.0, 1000.0, 1800.0]), M, C, step, A0)
    a1 = float(jb.paris_crack(1000.0, M, C, 75.0, A0))
    expected = float(jb.paris_crack(800.0, M, C, 90.0, a1))
    assert float(a_step[2]) == pytest.approx(expected, rel=1e-6)


def test_least_squares_fit_recovers_noise_free_parameters():
    n = np.arange(0, 1600, 100.0)
    a = np.asarray(jb.paris_crack(n, M, C, DSIGMA, A0))
    fit = jb.fit_paris(n, a, DSIGMA, a0=A0, m0=4.0, log_c0=-23.0)
    assert fit["m"] == pytest.approx(M, rel=1e-6)
    assert fit["log_c"] == pytest.approx(np.log(C), rel=1e-6)
    free = jb.fit_paris(n, a, DSIGMA, m0=4.0, log_c0=-23.0)
    assert free["a0"] == pytest.approx(A0, rel=1e-5)


def _tutorial(data_dir):
    d = np.loadtxt(data_dir / "paris_tutorial" / "crack_measurements.csv", delimiter=",",
                   skiprows=1)
    return d[:, 0], d[:, 1]


def test_nuts_on_the_tutorial_data_brackets_the_truth(data_dir):
    n, a = _tutorial(data_dir)
    post = jb.run_nuts(n, a, DSIGMA, key=jax.random.key(0))  # 4 chains x 1000
    assert post.divergences == 0 and not post.warnings
    for name in ("m", "log_c", "s"):
        assert post.summary[name]["r_hat"] < 1.01
        assert post.summary[name]["n_eff"] > 400
    # The truth (m 3.8, ln C -22.62) lies in the 90 % posterior intervals.
    assert post.summary["m"]["5.0%"] < M < post.summary["m"]["95.0%"]
    assert post.summary["log_c"]["5.0%"] < np.log(C) < post.summary["log_c"]["95.0%"]
    true_rul = float(jb.paris_cycles_to(0.05, M, C, DSIGMA, A0)) - 1500.0  # 1544.8
    rul = jb.rul_samples(post.samples, 1500.0, 0.05, DSIGMA, key=jax.random.key(1))
    p = jb.percentiles(rul)
    assert p["5"] < true_rul < p["95"]
    exact = jb.rul_samples(post.samples, 1500.0, 0.05, DSIGMA, noise=False)
    # The noise only shortens the RUL a little (first noisy crossing comes earlier).
    assert 0 < np.median(exact) - p["50"] < 0.1 * p["50"]


def test_prognostic_metrics():
    assert jb.relative_accuracy(1000.0, 900.0) == pytest.approx(0.9)
    r = np.concatenate([np.full(60, 1000.0), np.full(40, 2000.0)])
    out = jb.alpha_lambda(1000.0, r, alpha=0.2, beta=0.5)
    assert out["probability_mass"] == pytest.approx(0.6) and out["passed"]


@pytest.mark.parametrize("cycles, crack, message", [
    ([0, 200, 100], [0.01, 0.011, 0.012], "sorted"),
    ([0, 100, 200], [0.01, -0.011, 0.012], "> 0"),
    ([-100, 100, 200], [0.01, 0.011, 0.012], ">= 0"),
    ([0, 100, 200], [0.01, np.nan, 0.012], "NaN"),
])
def test_bad_measurements(cycles, crack, message):
    with pytest.raises(ValueError, match=message):
        jb.validate_measurements(cycles, crack)


def test_rul_cli_contract(data_dir, capsys):
    from jaxbearing.cli import main

    path = data_dir / "paris_tutorial" / "crack_measurements.csv"
    assert main(["rul", "--csv", str(path), "--threshold", "0.05", "--samples", "300",
                 "--chains", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["rul_percentiles"]) == {"5", "50", "95"}
    assert out["rul_percentiles"]["5"] < out["rul_percentiles"]["50"] < out[
        "rul_percentiles"]["95"]
    assert out["current_cycle"] == 1500.0
    assert {"m", "log_c", "s"} <= set(out["posterior"])
    assert "divergences" in out["diagnostics"] and "max_r_hat" in out["diagnostics"]


def test_rate_parametrisation_is_the_same_law():
    priors = jb.ParisPriors(rate_at=1e-5)
    m, log_c, dsigma = 4.3, -7.0, 4.2
    rate = priors.log_rate_of(m, log_c, dsigma)
    # ln(da/dN) at a_r from the law itself.
    expect = log_c + m * np.log(dsigma * np.sqrt(np.pi * 1e-5))
    assert float(rate) == pytest.approx(expect, rel=1e-14)
    assert float(priors.log_c_of(m, rate, dsigma)) == pytest.approx(log_c, rel=1e-14)
    with pytest.raises(ValueError, match="scale > 0"):
        jb.ParisPriors(m=(4.0, 0.0))
    with pytest.raises(ValueError, match="rate_at"):
        jb.ParisPriors(rate_at=-1.0)


def test_nuts_through_an_observation_map_recovers_a_synthetic_run():
    # Damage grows by the Paris law; the sensor reads h(a) = sqrt(1 + (g a / a_f)^2)-like
    # through a monotone map, with 2 % noise. The posterior must bracket the true m and
    # the RUL, with the failure defined on the damage.
    a_grid = np.linspace(0.0, 2e-3, 30)
    g = 0.3 * np.sqrt(a_grid / 2e-3)
    deg = jb.Degradation("outer", a_grid, a_grid, a_grid, {"rms": g}, None,
                         np.ones(30, bool))
    ind = jb.PhysicsLinkedIndicator.from_degradation(deg).calibrated(4.0)
    m_true, a0, n_fail = 4.0, 1e-5, 1e6
    c_true = float(jb.paris_cycles_to(2e-3, m_true, 1.0, 1.0, a0)) / n_fail
    n = np.linspace(0, n_fail, 41)[1:33]  # up to 80 % of life
    a = np.asarray(jb.paris_crack(n, m_true, c_true, 1.0, a0))
    h = np.asarray(ind(a)) * np.exp(0.02 * np.random.default_rng(0).normal(size=n.size))
    # A prior 0.5 off in the log rate at a0 (failure 1.65x sooner than the truth): the
    # chains then start where the path blows up before the data end, unless run_nuts
    # lowers the start (a regression: one chain used to run off to a noise s ~ 500).
    rate = jb.ParisPriors(rate_at=a0).log_rate_of(m_true, np.log(c_true), 1.0)
    priors = jb.ParisPriors(m=(4.0, 0.5), log_c=(float(rate) + 0.5, 1.0), noise=(0.02, 0.01),
                            rate_at=a0)
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        post = jb.run_nuts(n, h, 1.0, key=jax.random.key(0), a0=a0, priors=priors,
                           observe=ind, num_samples=400, num_warmup=400, num_chains=2)
    assert post.divergences == 0
    assert all(st["r_hat"] < 1.05 for st in post.summary.values())
    assert post.summary["s"]["mean"] < 0.05
    assert post.summary["m"]["5.0%"] < m_true < post.summary["m"]["95.0%"]
    rul = jb.rul_samples(post.samples, float(n[-1]), 2e-3, 1.0, noise=False)
    true_rul = n_fail - float(n[-1])
    p = jb.percentiles(rul)
    assert p["5"] < true_rul < p["95"]
    assert jb.relative_accuracy(true_rul, p["50"]) > 0.7
    # The noisy-path RUL through the map crosses h(a_f), near the exact one.
    noisy = jb.rul_samples(post.samples, float(n[-1]), 2e-3, 1.0, key=jax.random.key(1),
                           observe=ind, step=1e3)
    assert abs(np.median(noisy) - p["50"]) < 0.2 * p["50"]
    # A background of 1 in the samples is the map as given; a background without a map
    # is an error.
    with_b = {**post.samples, "background": np.ones_like(post.samples["m"])}
    same = jb.rul_samples(with_b, float(n[-1]), 2e-3, 1.0, key=jax.random.key(1),
                          observe=ind, step=1e3)
    assert np.allclose(same, noisy, rtol=1e-12)
    with pytest.raises(ValueError, match="no observe map"):
        jb.rul_samples(with_b, float(n[-1]), 2e-3, 1.0, key=jax.random.key(1))


def test_phm2012_score():
    out = jb.phm2012_score([100.0, 100.0, 100.0, 100.0], [100.0, 105.0, 80.0, 150.0])
    # Er = 0 -> 1; Er = -5 (late) -> 0.5; Er = +20 (early) -> 0.5; Er = -50 -> 2^-10.
    assert np.allclose(out["accuracy"], [1.0, 0.5, 0.5, 2.0**-10], rtol=1e-12)
    assert out["score"] == pytest.approx((2.0 + 2.0**-10) / 4, rel=1e-12)
    named = jb.phm2012_score({"a": 10.0, "b": 20.0}, {"b": 20.0, "a": 10.0})
    assert named["score"] == 1.0 and set(named["accuracy"]) == {"a", "b"}
    with pytest.raises(ValueError, match="same unit names"):
        jb.phm2012_score({"a": 1.0}, {"b": 1.0})
    with pytest.raises(ValueError, match="> 0"):
        jb.phm2012_score([0.0], [1.0])
    # Bayes action: a sharp distribution gives its value; a wide one a point below the
    # median (late errors cost more), which beats the median in expected score.
    assert jb.phm2012_point_estimate(np.full(100, 500.0)) == pytest.approx(500.0)
    r = np.random.default_rng(0).uniform(500.0, 1500.0, 4000)
    point = jb.phm2012_point_estimate(r)
    assert point < np.median(r)
    expected = [jb.phm2012_score(r, np.full(r.size, p))["score"] for p in (point, 1000.0)]
    assert expected[0] > expected[1]
    # Capped samples count as the horizon, which is itself a candidate: with 43 % capped
    # it is the Bayes action (expected A 0.43 against <= 0.37 for any point in the
    # body), with 10 % capped a point in the body is (checked by brute force).
    capped = np.concatenate([r, np.full(3000, 1e5)])
    assert jb.phm2012_point_estimate(capped, horizon=1e5) == 1e5
    few = np.concatenate([r, np.full(400, 1e5)])
    point = jb.phm2012_point_estimate(few, horizon=1e5)
    grid = np.concatenate([np.linspace(400.0, 1600.0, 601), [1e5]])
    brute = grid[np.argmax([jb.phm2012_score(few, np.full(few.size, g))["score"]
                            for g in grid])]
    assert point < 1500.0 and abs(point - brute) < 10.0
    with pytest.raises(ValueError, match="finite"):
        jb.phm2012_point_estimate([1.0, np.inf])


def test_derivatives_in_m_are_continuous_through_m_equal_two():
    # At m = 2 exactly the closed forms take their series branch; its derivative in m
    # must equal the general branch's, by central differences across m = 2.
    n, c, dsigma, a0, thr = 2000.0, 1e-9, DSIGMA, A0, 0.05
    for f, args in ((jb.paris_crack, (n,)), (jb.paris_cycles_to, (thr,))):
        at_two = float(jax.grad(lambda m: f(*args, m, c, dsigma, a0))(2.0))
        h = 1e-5
        fd = (float(f(*args, 2.0 + h, c, dsigma, a0))
              - float(f(*args, 2.0 - h, c, dsigma, a0))) / (2 * h)
        assert at_two == pytest.approx(fd, rel=1e-5)


def test_rul_cli_latent_crossing_matches_a_grid_posterior(data_dir, capsys):
    # Issue 16: failure is the latent crack crossing the threshold (no grid, no noise in
    # the prediction). An independent 2-D grid posterior over (m, ln C) (s sits at its
    # prior, N(1e-3, 1e-5^2), a0 fixed at 0.01) gives the RUL percentiles; NUTS through
    # the CLI must agree within 2 %.
    from scipy import stats

    from jaxbearing.cli import main

    path = data_dir / "paris_tutorial" / "crack_measurements.csv"
    cycles, crack = np.loadtxt(path, delimiter=",", skiprows=1, unpack=True)
    m = np.linspace(3.0, 5.0, 401)[:, None]
    log_c = np.linspace(-27.0, -19.0, 801)[None, :]
    a = np.asarray(jb.paris_crack(cycles[:, None, None], m, np.exp(log_c), DSIGMA, 0.01))
    ok = np.all(np.isfinite(a), axis=0)  # paths that blew up before 1500 cycles: weight 0
    a = np.where(np.isfinite(a), a, 1.0)
    s = 1e-3
    zeta = np.sqrt(np.log1p((s / a) ** 2))
    eta = np.log(a) - zeta**2 / 2
    loglik = np.sum(stats.norm.logpdf(np.log(crack[:, None, None]), eta, zeta)
                    - np.log(crack[:, None, None]), axis=0)
    loglik = np.where(ok, loglik, -np.inf)
    logp = loglik + stats.norm.logpdf(m, 4.0, 0.2) + stats.norm.logpdf(log_c, -23.0, 1.1)
    w = np.exp(logp - logp.max())
    p = 1 - m / 2
    k = np.exp(log_c) * (DSIGMA * np.sqrt(np.pi)) ** m
    with np.errstate(invalid="ignore", divide="ignore"):
        eol = np.where(ok, (0.05**p - 0.01**p) / (p * k), 0.0)
    rul = (eol - 1500.0).ravel()
    order = np.argsort(rul)
    cdf = np.cumsum(w.ravel()[order]) / w.sum()
    grid = {q: float(np.interp(q / 100, cdf, rul[order])) for q in (5, 50, 95)}
    assert main(["rul", "--csv", str(path), "--threshold", "0.05", "--a0", "0.01",
                 "--samples", "1000", "--chains", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["noise_in_prediction"] is False
    for q, v in grid.items():
        assert out["rul_percentiles"][str(q)] == pytest.approx(v, rel=0.02)


def test_the_models_crack_past_its_blow_up_is_finite_increasing_and_has_a_gradient():
    # m = 4 blows up at N_b = a0^p / (-p K); the model's crack is paris_crack below
    # A_MAX (1e3 m), continuous there, then finite and increasing through N_b and past
    # it, with a non-zero derivative in m and ln C (a constant stand-in had none).
    from jaxbearing.prognosis._paris_bayes import A_MAX, continued_crack

    m, c, a0 = 4.0, np.exp(-22.6), 0.01
    p, k = 1 - m / 2, c * (DSIGMA * np.sqrt(np.pi)) ** m
    n_b = a0**p / (-p * k)
    n = np.linspace(0.0, 3.0 * n_b, 3001)
    exact = np.asarray(jb.paris_crack(n, m, c, DSIGMA, a0))
    model = np.asarray(continued_crack(n, m, c, DSIGMA, a0))
    below = exact < A_MAX
    np.testing.assert_array_equal(model[below], exact[below])
    assert np.all(np.isfinite(model)) and np.all(np.diff(model) > 0)
    assert not np.all(np.isfinite(exact))  # the closed form is infinite past N_b
    i = int(np.argmax(~below))  # the first point past A_MAX: continuous at the switch
    assert model[i] == pytest.approx(A_MAX, rel=0.05)

    def log_size(m_, log_c):
        return jnp.sum(jnp.log(continued_crack(n[n > n_b], m_, jnp.exp(log_c), DSIGMA,
                                               a0)))

    g = jax.grad(log_size, argnums=(0, 1))(m, np.log(c))
    assert all(np.isfinite(float(v)) and float(v) > 0 for v in g)


def test_nuts_chains_start_at_dispersed_points_whose_paths_have_not_blown_up(data_dir):
    # Each chain its own prior draw (r-hat can then see a missed mode), with ln C
    # lowered where the path would blow up before twice the last measured cycle.
    from jaxbearing.prognosis._paris_bayes import _initial_points

    n, _ = _tutorial(data_dir)
    starts = _initial_points(jb.ParisPriors(), n, DSIGMA, None, jax.random.key(0), 8)
    assert len({round(s["m"], 12) for s in starts}) == 8
    assert len({round(s["log_c"], 12) for s in starts}) == 8
    for s in starts:
        a = jb.paris_crack(np.array([2 * n[-1] * 0.999]), s["m"], np.exp(s["log_c"]),
                           DSIGMA, s["a0"])
        assert np.all(np.isfinite(np.asarray(a)))
    # The prior's spread of m (0.2) shows in the starts.
    assert np.std([s["m"] for s in starts]) > 0.05


@pytest.mark.parametrize("m, log_c", [(4.0, -15.0), (1.99, -5.0), (2.01, -10.0),
                                       (2.5, -12.0)])
def test_the_model_density_and_its_gradient_are_finite_where_the_path_explodes(
        data_dir, m, log_c):
    # Parameters whose path blows up (m > 2) or overflows (m <= 2) among the tutorial's
    # cycles: the log density and its gradient stay finite (they were NaN: the crack
    # overflowed, or the likelihood's width underflowed to 0 beyond ln a ~ 350).
    from numpyro.infer.util import log_density

    from jaxbearing.prognosis._paris_bayes import paris_model

    n, a = _tutorial(data_dir)

    def lp(params):
        return log_density(paris_model, (jnp.asarray(n), DSIGMA),
                           {"crack_obs": jnp.asarray(a), "a0": 0.01}, params)[0]

    params = {"m": m, "log_c": log_c, "s": 1e-3}
    last = float(jb.paris_crack(n[-1], m, np.exp(log_c), DSIGMA, 0.01))
    assert not last < 1e3  # the path has exploded by the last cycle (inf or > 1 km)
    assert np.isfinite(float(lp(params)))
    assert all(np.isfinite(float(v)) for v in jax.grad(lp)(params).values())


@pytest.mark.parametrize("key, chains", [(10, 1), (13, 2)])
def test_nuts_starts_for_keys_that_once_failed(data_dir, key, chains):
    # NumPyro searches a start of its own even when the chains' starts are given; from
    # raw random points that search met a zero likelihood width and raised (keys 10 and
    # 13 on the tutorial data). It now starts from the first chain's point.
    n, a = _tutorial(data_dir)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # 10 draws: diagnostics complain
        post = jb.run_nuts(n, a, DSIGMA, key=jax.random.key(key), num_samples=10,
                           num_warmup=10, num_chains=chains)
    assert post.samples["m"].shape == (10 * chains,)
    assert np.all(np.isfinite(post.samples["m"]))
