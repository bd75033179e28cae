"""Two-stage degradation (healthy, onset, propagation) and its population model: the
propagation shape against the Paris law's closed form, the latent path's limits, the
posterior on synthetic histories with a known truth, censoring, and bad input."""

import dataclasses
import warnings

import jax
import numpy as np
import pytest

import jaxbearing as jb
from jaxbearing.prognosis._two_stage import _paris_log_fraction


def test_paris_shape_is_the_closed_form_with_c_eliminated():
    # A spall from a0 to af under the Paris law, its duration D from the closed form: the
    # normalised log size at N = s D equals the shape u(s) (the indicator prop. to a).
    m, c, dsigma, a0, af = 3.3, 2e-12, 80.0, 1e-4, 2e-3
    duration = float(jb.paris_cycles_to(af, m, c, dsigma, a0))
    s = np.linspace(0.0, 1.0, 41)
    a = np.asarray(jb.paris_crack(s * duration, m, c, dsigma, a0))
    expected = np.log(a / a0) / np.log(af / a0)
    prop = jb.Propagation("paris")
    got = np.asarray(prop.fraction(s, m, np.log(af / a0)))
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)
    # m = 2 is exponential growth: u = s, and the series near it joins the exact form.
    np.testing.assert_allclose(np.asarray(prop.fraction(s, 2.0, 1.3)), s, atol=1e-15)
    for q in (0.99e-4, 1.01e-4, -1.01e-4):
        series = s + 0.5 * q * s * (1 - s)
        exact = np.log1p(np.expm1(q) * s) / q
        np.testing.assert_allclose(np.asarray(_paris_log_fraction(s, q)),
                                   series if abs(q) < 1e-4 else exact, atol=1e-12)
        np.testing.assert_allclose(series, exact, atol=1e-9)


def test_paris_shape_through_an_observe_map_spans_zero_to_one():
    x = np.linspace(0.0, 3e-3, 7)
    curve = jb.MonotoneInterpolant.fit(x, 1.0 + 500.0 * x**1.5)
    prop = jb.Propagation("paris", observe=curve, a0=1e-5, af=3e-3)
    s = np.linspace(0.0, 1.0, 101)
    u = np.asarray(prop.fraction(s, 3.0, 0.0))
    assert u[0] == pytest.approx(0.0, abs=1e-12) and u[-1] == pytest.approx(1.0, rel=1e-12)
    assert np.all(np.diff(u) >= -1e-12)


def test_latent_path_is_flat_before_onset_and_at_the_failure_level_at_failure():
    t = np.array([0.0, 500.0, 900.0, 1000.0 + 400.0, 1000.0 + 800.0])
    path, u = jb.prognosis.latent_path(t, onset=1000.0, duration=800.0, rise=1.5, beta=0.1,
                                       m=2.0, propagation=jb.Propagation(), smoothing=5.0)
    path = np.asarray(path)
    # 20 smoothing widths before the onset the hinge is exp(-20) * 5 s from zero.
    np.testing.assert_allclose(path[:3], 0.1, atol=1e-8)
    assert path[3] == pytest.approx(0.1 + 1.5 * 0.5, abs=1e-8)
    assert path[4] == pytest.approx(0.1 + 1.5, abs=1e-12)  # failure: beta + A exactly


def _history(key, onset, duration, rise, noise, stop, step=100.0):
    t = np.arange(step, stop + step / 2, step)
    path, _ = jb.prognosis.latent_path(t, onset=onset, duration=duration, rise=rise,
                                       beta=0.0, m=2.0, propagation=jb.Propagation(),
                                       smoothing=step / 2)
    y = np.asarray(path) + noise * np.asarray(jax.random.normal(key, t.shape))
    return t, np.exp(y)


def _prior(onset, duration, rise, noise, spread=0.5):
    names = jb.Propagation().names
    mean = np.log([onset, duration, rise, noise, 0.2])
    return jb.TwoStagePrior(names, mean, np.diag([spread, spread, 0.3, 0.3, 0.3]) ** 2)


def _run(t, h, prior, key, **kw):
    # Short chains: diagnostics warnings are recorded, and the chains' agreement on the
    # failure time is asserted (r-hat < 1.05) instead.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        post = jb.run_two_stage(t, h, prior=prior, key=key, num_samples=300,
                                num_warmup=300, num_chains=4, **kw)
    assert post.summary["failure_time"]["r_hat"] < 1.05
    return post


def test_posterior_brackets_the_true_failure_time_of_a_rising_unit(getkey):
    onset, duration, rise, noise = 6000.0, 2000.0, 1.4, 0.05
    t, h = _history(getkey(), onset, duration, rise, noise, stop=7200.0)
    # The prior's centre is off the truth by 30 % in onset and duration.
    prior = _prior(1.3 * onset, 0.7 * duration, rise, noise)
    post = _run(t, h, prior, getkey())
    true_rul = onset + duration - t[-1]
    lo, hi = np.percentile(post.rul, [5, 95])
    assert lo <= true_rul <= hi
    # The data (12 blocks of rise) place the onset within 300 s (3 blocks).
    assert abs(np.median(post.samples["onset"]) - onset) < 300.0
    assert set(post.summary) >= {"onset", "duration", "rise", "noise", "beta",
                                 "failure_time"}
    assert "m" not in post.summary  # the exponential shape has no exponent


def test_a_flat_unit_gets_time_to_onset_plus_propagation_and_stays_alive(getkey):
    # Flat for 5000 s; the prior puts the onset at 4000 s (median), so the posterior onset
    # must move past now; every draw's RUL is the onset's remainder plus the duration.
    t, h = _history(getkey(), 1e9, 1000.0, 1.4, 0.05, stop=5000.0)
    prior = _prior(4000.0, 1000.0, 1.4, 0.05)
    post = _run(t, h, prior, getkey())
    assert np.mean(post.samples["onset"] > 4800.0) > 0.9
    np.testing.assert_allclose(post.rul, np.maximum(
        post.samples["onset"] + post.samples["duration"] - t[-1], 0.0))
    assert np.median(post.rul) > np.median(post.samples["duration"])
    assert np.mean(post.rul == 0.0) < 0.01  # alive at now: censoring keeps it running


def test_censoring_makes_the_difference_for_a_unit_past_the_failure_level(getkey):
    # The indicator has risen past the prior's failure level: without knowing the unit
    # still runs, most draws say it has failed (RUL 0); alive, none do.
    onset, duration, rise = 3000.0, 1000.0, 2.0
    t, h = _history(getkey(), onset, duration, rise, 0.05, stop=4100.0)
    prior = _prior(onset, duration, 1.0, 0.05, spread=0.3)
    dead = _run(t, h, prior, getkey(), alive=False)
    alive = _run(t, h, prior, getkey(), alive=True)
    assert np.mean(dead.rul == 0.0) > 0.5
    # Alive: no draw fails more than one smoothing width (50 s, the factor's -10 nats)
    # before now.
    assert np.mean(alive.samples["failure_time"] < t[-1] - 50.0) < 0.01


def _importance_quantiles(t, h, prior, now, fraction, levels, n=200_000, seed=0):
    """Failure-time quantiles of the posterior by importance sampling, independent of
    NUTS: prior draws weighted by the Student-t likelihood of the data and the cut's
    factor 1 / (T_f (hi - lo)) on lo <= now / T_f <= hi (hard edges)."""
    import scipy.stats

    rng = np.random.default_rng(seed)
    z = rng.multivariate_normal(prior.mean, prior.cov, size=n)
    p = {k: np.asarray(v) for k, v in jb.prognosis._two_stage.unpack(z, prior.names).items()}
    beta = prior.beta[0] + prior.beta[1] * rng.standard_normal(n)
    x = 50.0 * np.logaddexp(0.0, (t[None, :] - p["onset"][:, None]) / 50.0)  # w = 50 s
    u = np.minimum(x / p["duration"][:, None], 1.0)
    mean = beta[:, None] + p["rise"][:, None] * u
    scale = p["noise"][:, None] * (1.0 + p["kappa"][:, None] * u)
    logw = scipy.stats.t.logpdf(np.log(h)[None, :], jb.prognosis._two_stage.NU, mean,
                                scale).sum(axis=1)
    failure = p["onset"] + p["duration"]
    lo, hi = fraction
    inside = (now / failure >= lo) & (now / failure <= hi)
    logw = np.where(inside, logw - np.log(failure * (hi - lo)), -np.inf)
    w = np.exp(logw - logw.max())
    order = np.argsort(failure)
    cdf = np.cumsum(w[order]) / w.sum()
    ess = w.sum() ** 2 / np.sum(w**2)
    return np.interp(levels, cdf, failure[order]), ess


def test_a_cut_at_a_fraction_of_the_life_is_the_posterior_importance_sampling_gives(getkey):
    # A unit flat for 3000 s, cut at a fraction of its life uniform on [0.3, 0.95]: the
    # failure time's posterior from NUTS against importance sampling of the same model
    # (2e5 prior draws, their effective size asserted). The cut is informative: it
    # bounds the life by now / 0.3 and weighs it by 1 / T_f, so the RUL is shorter than
    # with the censoring alone, which treats now as independent of the life.
    t, h = _history(getkey(), 1e9, 1000.0, 1.4, 0.06, stop=3000.0)
    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    levels = np.array([0.1, 0.5, 0.9])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        cut = jb.run_two_stage(t, h, prior=prior, key=getkey(), num_samples=1000,
                               num_warmup=500, num_chains=4, smoothing=50.0,
                               now_fraction=(0.3, 0.95))
        censored = jb.run_two_stage(t, h, prior=prior, key=getkey(), num_samples=1000,
                                    num_warmup=500, num_chains=4, smoothing=50.0)
    expected, ess = _importance_quantiles(t, h, prior, t[-1], (0.3, 0.95), levels)
    assert ess > 1000  # 1900 measured: the quantiles to about 1 %
    got = np.quantile(cut.samples["failure_time"], levels)
    # 4000 draws: the 10/50/90 % quantiles to about 1 % of the failure time; 3 % allowed.
    np.testing.assert_allclose(got, expected, rtol=0.03)  # 1.0-1.5 % measured
    assert np.max(cut.samples["failure_time"]) < t[-1] / 0.3 * 1.01
    # Median RUL 3190 s cut, 4200 s censored (measured).
    assert np.median(cut.rul) < 0.85 * np.median(censored.rul)
    with pytest.raises(ValueError, match="now_fraction"):
        jb.run_two_stage(t, h, prior=prior, key=getkey(), now_fraction=(0.9, 0.3))
    with pytest.raises(ValueError, match="alive"):
        jb.run_two_stage(t, h, prior=prior, key=getkey(), now_fraction=(0, 1), alive=False)


def test_a_batch_of_units_padded_to_one_length_is_each_units_own_posterior(getkey):
    # Three units of different lengths, cut at a fraction of their lives uniform on
    # [0.3, 0.95], two per call (the last call ragged): A flat at a healthy log level of
    # 0.3 (padded: padding that leaked in would pull it to 0), B rising (the longest),
    # C flat and shortest (padded). A's and C's failure-time quantiles against
    # importance sampling of their own model (1e6 draws, effective size about 1e4; 3 %
    # allowed, up to 1.6 % measured from 4000 correlated NUTS draws); B, where
    # importance sampling has too few effective draws, brackets its truth.
    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    t_a, h_a = _history(getkey(), 1e9, 1000.0, 1.4, 0.06, stop=3000.0)
    units = [(t_a, h_a * np.exp(0.3)),
             _history(getkey(), 2500.0, 1500.0, 1.3, 0.06, stop=3500.0),
             _history(getkey(), 1e9, 1000.0, 1.4, 0.06, stop=2000.0)]
    levels = np.array([0.1, 0.5, 0.9])
    posts = jb.run_two_stage_batch([t for t, _ in units], [h for _, h in units],
                                   prior=prior, key=getkey(), num_samples=1000,
                                   num_warmup=500, num_chains=4, smoothing=50.0,
                                   now_fraction=(0.3, 0.95), chunk=2)
    assert len(posts) == 3
    for name, (t, h), post in zip("ABC", units, posts):
        assert post.now == t[-1] and post.samples["failure_time"].shape == (4000,)
        assert post.summary["failure_time"]["r_hat"] < 1.05
        np.testing.assert_allclose(post.rul, np.maximum(post.samples["failure_time"]
                                                        - t[-1], 0.0))
        if name == "B":
            lo, hi = np.percentile(post.samples["failure_time"], [5, 95])
            assert lo < 4000.0 < hi
            assert abs(np.median(post.samples["onset"]) - 2500.0) < 300.0
            continue
        expected, ess = _importance_quantiles(t, h, prior, t[-1], (0.3, 0.95), levels,
                                              n=1_000_000)
        assert ess > 5000
        np.testing.assert_allclose(np.quantile(post.samples["failure_time"], levels),
                                   expected, rtol=0.03)
    assert abs(np.median(posts[0].samples["beta"]) - 0.3) < 0.05


def test_a_units_draws_do_not_depend_on_the_other_units_and_legacy_keys_work(getkey):
    # Unit i's chain keys and starting draws derive from i alone: the longest unit run
    # alone and first in a batch of three (one unit per call, the same program) gives
    # the same draws, bit for bit; the other units' draws differ from it.
    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    units = [_history(getkey(), 1e9, 1000.0, 1.4, 0.06, stop=stop)
             for stop in (3000.0, 2000.0, 2500.0)]
    key = getkey()
    run = {"num_samples": 50, "num_warmup": 50, "num_chains": 2, "chunk": 1}
    alone = jb.run_two_stage_batch([units[0][0]], [units[0][1]], prior=prior, key=key,
                                   **run)
    batch = jb.run_two_stage_batch([t for t, _ in units], [h for _, h in units],
                                   prior=prior, key=key, **run)
    np.testing.assert_array_equal(alone[0].samples["failure_time"],
                                  batch[0].samples["failure_time"])
    assert not np.array_equal(batch[0].samples["failure_time"],
                              batch[1].samples["failure_time"])
    legacy = jb.run_two_stage_batch([units[0][0]], [units[0][1]], prior=prior,
                                    key=jax.random.PRNGKey(0), num_samples=20,
                                    num_warmup=20, num_chains=2)
    assert legacy[0].rul.shape == (40,)


def test_padding_is_masked_out_of_the_batch_density_exactly():
    # The log density (and its gradient) of a unit padded with 40 dummy observations
    # equals the unpadded one: the batch samples each unit's own posterior.
    from numpyro.infer.util import log_density

    from jaxbearing.prognosis._two_stage import unit_model

    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    t, h = _history(jax.random.key(0), 3000.0, 1000.0, 1.4, 0.06, stop=3500.0)
    tp, yp = np.concatenate([t, np.full(40, t[-1])]), np.concatenate([np.log(h),
                                                                     np.zeros(40)])
    mask = np.arange(tp.size) < t.size
    kw = {"names": prior.names, "propagation": jb.Propagation(), "smoothing": 50.0,
          "alive_at": float(t[-1])}
    tril = np.linalg.cholesky(prior.cov)

    def density(params, data):
        return log_density(unit_model, (*data, prior.mean, tril, *prior.beta), kw,
                           params)[0]

    params = {"z": prior.mean + 0.1, "beta": 0.02}
    full = (t, np.log(h), None)
    padded = (tp, yp, mask)
    assert float(density(params, padded)) == pytest.approx(float(density(params, full)),
                                                           rel=1e-13)
    g_full = jax.grad(density)(params, full)
    g_pad = jax.grad(density)(params, padded)
    np.testing.assert_allclose(g_pad["z"], g_full["z"], rtol=1e-12)
    # Unmasked, the dummy observations would count: the test can fail.
    assert abs(float(density(params, (tp, yp, None))) - float(density(params, full))) > 1


def test_unit_density_is_the_model_written_out_with_noise_growing_with_the_rise():
    # The unit model's log density on a rising unit, at parameters with a large noise
    # growth (kappa up to 3), against the model written out with scipy: the prior's
    # multivariate Normal and beta's Normal, the Student-t observations with scale
    # sigma (1 + kappa u), and the censoring or the cut's factor. Dropping kappa (or the
    # cut's 1 / T_f, or the censoring) moves it by nats, far beyond the 1e-12 asserted.
    import scipy.special
    import scipy.stats
    from numpyro.infer.util import log_density

    from jaxbearing.prognosis._two_stage import NU, unit_model

    w = 50.0
    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    t, h = _history(jax.random.key(1), 3000.0, 1000.0, 1.4, 0.06, stop=3900.0)
    y, now = np.log(h), float(t[-1])
    tril = np.linalg.cholesky(prior.cov)
    rng = np.random.default_rng(0)

    def reference(z, beta, now_fraction):
        onset, duration, rise, noise, kappa = np.exp(z)
        failure = onset + duration
        u = np.minimum(w * np.logaddexp(0.0, (t - onset) / w) / duration, 1.0)
        lp = (scipy.stats.multivariate_normal(prior.mean, prior.cov).logpdf(z)
              + scipy.stats.norm(*prior.beta).logpdf(beta)
              + scipy.stats.t.logpdf(y, NU, beta + rise * u, noise * (1 + kappa * u)).sum())
        sig = scipy.special.log_expit
        if now_fraction is None:
            return lp + sig(10 * (failure - now) / w)
        lo, hi = now_fraction
        return (lp + sig(10 * (hi * failure - now) / w) + sig(10 * (now - lo * failure) / w)
                - np.log(failure * (hi - lo)))

    checked = 0
    # the last point fails 5 s after now: the censoring's factor is -0.31 there
    points = [np.log([3100.0, 1200.0, 1.5, 0.05, kappa]) + 0.05 * rng.standard_normal(5)
              for kappa in (0.5, 3.0)] + [np.log([3000.0, now + 5.0 - 3000.0, 1.5, 0.05, 3.0])]
    for z in points:
        for now_fraction in (None, (0.3, 0.95)):
            kw = {"names": prior.names, "propagation": jb.Propagation(), "smoothing": w,
                  "alive_at": now, "now_fraction": now_fraction}
            got = float(log_density(unit_model, (t, y, None, prior.mean, tril, *prior.beta),
                                    kw, {"z": z, "beta": 0.01})[0])
            expected = reference(z, 0.01, now_fraction)
            assert got == pytest.approx(expected, rel=1e-12, abs=1e-9)
            checked += 1
    assert checked == 6
    # The case can tell: at the last point the unit has risen (u up to 0.99), so the
    # noise growth changes the observations' density by 9.8 nats (kappa 3 against 0).
    onset, duration, rise, noise, _ = np.exp(z)
    u = np.minimum(w * np.logaddexp(0.0, (t - onset) / w) / duration, 1.0)
    obs = [scipy.stats.t.logpdf(y, NU, 0.01 + rise * u, noise * (1 + k * u)).sum()
           for k in (3.0, 0.0)]
    assert u.max() > 0.9 and abs(obs[0] - obs[1]) > 5.0


def test_batch_input_is_checked_before_sampling(getkey):
    prior = _prior(5000.0, 1500.0, 1.3, 0.06)
    t, h = _history(getkey(), 1e9, 1000.0, 1.4, 0.06, stop=2000.0)
    for kwargs, phrase in (({"nows": [1.0]}, "before its last observation"),
                           ({"nows": 1.0}, "before its last observation"),
                           ({"nows": [3000.0, 4000.0]}, "one value per unit"),
                           ({"prior": [prior, prior]}, "one per unit"),
                           ({"now_fraction": (0.9, 0.3)}, "now_fraction"),
                           ({"num_chains": 0}, "num_chains")):
        args = {"prior": prior, **kwargs}
        with pytest.raises(ValueError, match=phrase):
            jb.run_two_stage_batch([t], [h], key=getkey(), **args)
    with pytest.raises(ValueError, match="unit 1: .*NaN"):
        jb.run_two_stage_batch([t, t], [h, h * np.nan], prior=prior, key=getkey())
    with pytest.raises(ValueError, match="sequences of 1-D arrays"):
        jb.run_two_stage_batch(t, h, prior=prior, key=getkey())
    with pytest.raises(ValueError, match="smoothing must be one number or one per unit"):
        jb.run_two_stage_batch([t, t, t], [h, h, h], prior=prior, key=getkey(),
                               smoothing=[50.0, 50.0])


def test_population_recovers_the_units_onsets_and_predicts_a_new_unit(getkey):
    truth = [(4000.0, 800.0), (6000.0, 600.0), (8000.0, 1200.0), (5000.0, 900.0)]
    times, inds = [], []
    for onset, duration in truth:
        t, h = _history(getkey(), onset, duration, 1.2, 0.05, stop=onset + duration)
        times.append(t)
        inds.append(h)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pop = jb.fit_population(times, inds, ["a", "a", "b", "b"], key=getkey(),
                                units=list("ABCD"), num_samples=200, num_warmup=300,
                                num_chains=2)
    onsets = np.median(pop.samples["onset"], axis=0)
    np.testing.assert_allclose(onsets, [o for o, _ in truth], atol=300.0)
    # One mode here: the two chains' mean log densities agree within the warning's 2 nats.
    assert len(pop.chain_log_density) == 2
    assert abs(np.subtract(*pop.chain_log_density)) < 2.0
    np.testing.assert_allclose(pop.lives, [o + d for o, d in truth])
    prior = pop.prior_for("a", key=getkey())
    assert prior.names == jb.Propagation().names
    assert prior.draws.shape[1] == len(prior.names)
    # The predictive duration is centred on the units' mean log duration (6.74), not on
    # the hyperprior's centre ln(0.1 x median life) = 6.44.
    log_duration = prior.summary()["log_duration"]
    assert abs(log_duration["mean"] - np.mean(np.log([d for _, d in truth]))) < 0.2
    new = pop.prior_for(None, key=getkey())  # a new condition: its offset is drawn
    assert np.isfinite(new.summary()["log_onset"]["sd"])
    with pytest.raises(ValueError, match="not among the population"):
        pop.prior_for("c", key=getkey())
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError, match="draws_per_sample must be an integer >= 1"):
            pop.prior_for("a", key=getkey(), draws_per_sample=bad)


def test_population_life_split_factor_integrates_to_the_density_of_the_life():
    # One unit of life E: integrating the model's factor over the share f (uniform base
    # measure) must give the density of E = tau + D for independent lognormal tau, D.
    from numpyro import handlers

    mu_on, sd_on, mu_du, sd_du, life = np.log(6000.0), 0.4, np.log(900.0), 0.7, 7500.0
    f = np.linspace(1e-6, 1 - 1e-6, 200_001)
    fixed = {"mu_onset": mu_on, "sd_onset": sd_on, "mu_duration": mu_du,
             "sd_duration": sd_du, "sd_condition": 0.0, "share": f}
    model = handlers.substitute(jb.prognosis.population_model, data=fixed)
    trace = handlers.trace(handlers.seed(model, 0)).get_trace(
        np.zeros((f.size, 3)) + np.arange(3.0), np.zeros((f.size, 3)),
        np.zeros((f.size, 3), bool), np.full(f.size, life), np.zeros(f.size, int), 1,
        propagation=jb.Propagation(), smoothing=1.0, median_life=life)
    # Each share f is one "unit" of the same life: the factor sums their terms.
    from scipy import integrate, stats

    on, du = (1 - f) * life, f * life
    log_terms = (stats.norm.logpdf(np.log(on), mu_on, sd_on)
                 + stats.norm.logpdf(np.log(du), mu_du, sd_du) - np.log(du) - np.log1p(-f))
    # The model's summed factor equals the sum of these per-unit terms (to rounding).
    total = float(trace["life_split"]["fn"].log_prob(trace["life_split"]["value"]))
    assert total == pytest.approx(float(np.sum(log_terms)), rel=1e-12)
    integral = integrate.trapezoid(np.exp(log_terms), f)
    tau = np.linspace(1.0, life - 1.0, 400_001)
    density = integrate.trapezoid(stats.lognorm.pdf(tau, sd_on, scale=np.exp(mu_on))
                                  * stats.lognorm.pdf(life - tau, sd_du, scale=np.exp(mu_du)),
                                  tau)
    assert integral == pytest.approx(density, rel=1e-4)


def test_a_propagation_per_condition_gives_each_unit_its_own_conditions_shape(getkey,
                                                                           monkeypatch):
    # The population density with one shape per condition must equal, unit by unit, the
    # density with that unit's condition's shape alone (a unit masked out contributes
    # nothing), and with both units observed the sum of the two.
    from numpyro import handlers

    x = np.linspace(0.0, 3e-3, 7)
    curve = jb.MonotoneInterpolant.fit(x, 1.0 + 500.0 * x**1.5)
    physics = jb.Propagation("paris", observe=curve, a0=1e-5, af=3e-3)
    plain = jb.Propagation("paris")
    t = np.tile(np.linspace(100.0, 2000.0, 20), (2, 1))
    y = np.stack([np.linspace(0.0, 1.2, 20) ** 2, np.linspace(0.0, 1.0, 20) ** 3])
    masks = {"first": np.array([[True] * 20, [False] * 20]),
             "second": np.array([[False] * 20, [True] * 20]), "both": np.ones((2, 20), bool)}

    def obs(propagation, condition, observed):
        model = handlers.seed(jb.prognosis.population_model, 0)  # the same draws each time
        trace = handlers.trace(model).get_trace(
            t, y, masks[observed], np.array([2000.0, 2000.0]), np.array(condition), 2,
            propagation=propagation, smoothing=50.0, median_life=2000.0)
        return float(trace["obs"]["fn"].log_prob(trace["obs"]["value"]))

    both = (plain, physics)
    assert obs(both, [0, 1], "first") == pytest.approx(obs(plain, [0, 1], "first"), rel=1e-12)
    assert obs(both, [1, 0], "first") == pytest.approx(obs(physics, [1, 0], "first"),
                                                       rel=1e-12)
    assert obs(both, [0, 1], "both") == pytest.approx(
        obs(plain, [0, 1], "first") + obs(physics, [0, 1], "second"), rel=1e-12)
    assert abs(obs(physics, [0, 1], "first") - obs(plain, [0, 1], "first")) > 1.0
    assert abs(obs(physics, [0, 1], "second") - obs(plain, [0, 1], "second")) > 1.0
    with pytest.raises(ValueError, match="need 1 or 2 propagations"):
        obs((plain, physics, plain), [0, 1], "both")

    # fit_population hands the model the shapes in the order of its condition indices.
    times, inds = [], []
    for onset, duration in [(4000.0, 800.0), (6000.0, 600.0), (5000.0, 900.0)]:
        t1, h1 = _history(getkey(), onset, duration, 1.2, 0.05, stop=onset + duration)
        times.append(t1)
        inds.append(h1)
    conditions, shapes = ["b", "a", "a"], {"a": physics, "b": plain}  # "b" is index 0
    seen = {}
    real = jb.prognosis._population.population_model

    def spy(t, y, mask, ends, condition, n_conditions, **kw):
        seen.update(condition=np.asarray(condition), propagation=kw["propagation"])
        return real(t, y, mask, ends, condition, n_conditions, **kw)

    monkeypatch.setattr(jb.prognosis._population, "population_model", spy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pop = jb.fit_population(times, inds, conditions, key=getkey(), propagation=shapes,
                                num_samples=30, num_warmup=30, num_chains=1)
    assert [seen["propagation"][i] for i in seen["condition"]] == [shapes[c] for c in
                                                                  conditions]
    assert pop.propagation_for("a") is physics and pop.propagation_for("b") is plain
    assert len(pop.chain_log_density) == 1 and np.isfinite(pop.chain_log_density[0])
    with pytest.raises(ValueError, match="no shape to the conditions \\['a'\\]"):
        jb.fit_population(times, inds, conditions, key=getkey(), propagation={"b": plain})
    with pytest.raises(ValueError, match="share one kind"):
        jb.fit_population(times, inds, conditions, key=getkey(),
                          propagation={"a": physics, "b": jb.Propagation()})
    with pytest.raises(ValueError, match="or a mapping"):
        jb.fit_population(times, inds, conditions, key=getkey(), propagation="paris")
    with pytest.raises(ValueError, match="not a Propagation"):
        jb.fit_population(times, inds, conditions, key=getkey(),
                          propagation={"a": physics, "b": "paris"})
    with pytest.raises(ValueError, match="has no propagation of its own"):
        pop.propagation_for("c")


def test_paris_population_and_prior_carry_the_exponent(getkey):
    times, inds = [], []
    for onset, duration in [(4000.0, 800.0), (6000.0, 600.0), (5000.0, 900.0)]:
        t, h = _history(getkey(), onset, duration, 1.2, 0.05, stop=onset + duration)
        times.append(t)
        inds.append(h)
    prop = jb.Propagation("paris")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pop = jb.fit_population(times, inds, ["a"] * 3, key=getkey(), propagation=prop,
                                num_samples=100, num_warmup=150, num_chains=2)
    prior = pop.prior_for("a", key=getkey())
    assert prior.names == prop.names and "m" in prior.names
    m = prior.summary()["m"]
    assert np.isfinite(m["mean"]) and m["sd"] > 0
    assert np.all(np.isfinite(pop.samples["m"]))


def test_a_run_without_a_propagation_takes_the_one_its_prior_was_drawn_for(getkey):
    t, h = _history(getkey(), 1e9, 1000.0, 1.0, 0.05, stop=2000.0)
    base = _prior(3000.0, 1000.0, 1.0, 0.05)
    paris = jb.Propagation("paris")
    prior = jb.TwoStagePrior(paris.names, np.append(base.mean[:4], [3.0, base.mean[4]]),
                             np.diag([0.5, 0.5, 0.3, 0.3, 0.5, 0.3]) ** 2, propagation=paris)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        post = jb.run_two_stage(t, h, prior=prior, key=getkey(), num_samples=20,
                                num_warmup=20, num_chains=1)
    assert "m" in post.samples  # the Paris exponent: the prior's shape was used
    from jaxbearing.prognosis._paris_bayes import nuts_notes

    frozen = nuts_notes({"onset": {"r_hat": np.nan, "n_eff": np.nan}}, 0)
    assert frozen == ["r_hat and effective samples of onset are undefined: its chains did "
                      "not move"]


def test_bad_input_is_refused_before_sampling(getkey):
    t, h = _history(getkey(), 1e9, 1000.0, 1.0, 0.05, stop=2000.0)
    prior = _prior(3000.0, 1000.0, 1.0, 0.05)
    with pytest.raises(ValueError, match="NaN"):
        jb.run_two_stage(t, np.where(t > 500, np.nan, h), prior=prior, key=getkey())
    with pytest.raises(ValueError, match="> 0"):
        jb.run_two_stage(t, -h, prior=prior, key=getkey())
    with pytest.raises(ValueError, match="before the last observation"):
        jb.run_two_stage(t, h, prior=prior, key=getkey(), now=t[-1] - 10)
    with pytest.raises(ValueError, match="the prior is over .*propagation_for"):
        jb.run_two_stage(t, h, prior=prior, key=getkey(), propagation=jb.Propagation("paris"))
    with pytest.raises(ValueError, match="must be a jb.Propagation, got str"):
        jb.run_two_stage(t, h, prior=prior, key=getkey(), propagation="exponential")
    for bad, phrase in (({"target_accept": 99}, "target_accept must lie in"),
                        ({"target_accept": 0.0}, "target_accept must lie in"),
                        ({"num_chains": 0}, "num_chains must be an integer >= 1"),
                        ({"num_samples": 2.5}, "num_samples must be an integer")):
        with pytest.raises(ValueError, match=phrase):
            jb.run_two_stage(t, h, prior=prior, key=getkey(), **bad)
        with pytest.raises(ValueError, match=phrase):
            jb.fit_population([t, t], [h, h], ["a", "a"], key=getkey(), **bad)
    # A prior that knows its shape refuses another one.
    x = np.linspace(0.0, 3e-3, 7)
    physics = jb.Propagation("paris", observe=jb.MonotoneInterpolant.fit(x, 1.0 + 500 * x),
                             a0=1e-5, af=3e-3)
    names = physics.names
    own = jb.TwoStagePrior(names, np.append(prior.mean[:4], [3.0, prior.mean[4]]),
                           np.diag([0.5, 0.5, 0.3, 0.3, 0.5, 0.3]) ** 2, propagation=physics)
    with pytest.raises(ValueError, match="drawn for another propagation"):
        jb.run_two_stage(t, h, prior=own, key=getkey(), propagation=jb.Propagation("paris"))
    with pytest.raises(ValueError, match="drawn for different propagations"):
        jb.run_two_stage_batch([t, t], [h, h], key=getkey(), prior=[
            own, dataclasses.replace(own, propagation=jb.Propagation("paris"))])
    with pytest.raises(ValueError, match="propagation must be a Propagation over its names"):
        dataclasses.replace(prior, propagation=physics)
    with pytest.raises(ValueError, match="positive definite"):
        jb.TwoStagePrior(prior.names, prior.mean, -np.eye(5))
    with pytest.raises(ValueError, match="'exponential' or 'paris'"):
        jb.Propagation("linear")
    with pytest.raises(ValueError, match="0 < a0 < af"):
        jb.Propagation("paris", observe=lambda a: a, a0=1e-3, af=1e-4)
    with pytest.raises(ValueError, match=">= 2 units"):
        jb.fit_population([t], [h], ["a"], key=getkey())



def test_infinite_or_inconsistent_settings_are_refused_before_sampling(getkey):
    # Each of these ran before: `now = inf` froze the batch's chains (median RUL 0, every
    # transition divergent), `smoothing = inf` gave a number, a constant map a NaN shape,
    # a falling map a rising one, a wrong number of unit names mislabelled the units.
    t, h = _history(getkey(), 1e9, 1000.0, 1.0, 0.05, stop=2000.0)
    prior = _prior(3000.0, 1000.0, 1.0, 0.05)
    for kw, phrase in (({"now": np.inf}, "now must be finite"),
                       ({"smoothing": np.inf}, "smoothing must be finite")):
        with pytest.raises(ValueError, match=phrase):
            jb.run_two_stage(t, h, prior=prior, key=getkey(), **kw)
    with pytest.raises(ValueError, match="unit 1: now must be finite"):
        jb.run_two_stage_batch([t, t], [h, h], prior=prior, key=getkey(),
                               nows=[t[-1], np.inf])
    with pytest.raises(ValueError, match="smoothing must be finite"):
        jb.run_two_stage_batch([t, t], [h, h], prior=prior, key=getkey(), smoothing=np.inf)
    with pytest.raises(ValueError, match="units must name each of the 2 units"):
        jb.fit_population([t, t], [h, h], ["a", "a"], key=getkey(), units=["X"])
    with warnings.catch_warnings():  # (these units never rose: warned, see below)
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(ValueError, match="smoothing must be finite"):
            jb.fit_population([t, t], [h, h], ["a", "a"], key=getkey(), smoothing=np.inf)
    # (a MonotoneInterpolant refuses such data itself; a plain function is not checked)
    for g in (lambda a: 1.0 + 0.0 * a, lambda a: 2.0 - 300.0 * a, lambda a: a - 1.0):
        with pytest.raises(ValueError, match="must be positive and rise from a0 to af"):
            jb.Propagation("paris", observe=g, a0=1e-5, af=3e-3)
    with pytest.raises(ValueError, match="used only with an observe map"):
        jb.Propagation("paris", a0=3e-3, af=1e-5)
    for beta in ((np.nan, 0.5), (np.inf, 0.5), (0.0, np.inf), (0.0, 0.0)):
        with pytest.raises(ValueError, match="beta prior must be a finite"):
            dataclasses.replace(prior, beta=beta)



def test_data_in_another_unit_than_the_prior_is_warned_and_names_are_tuples(getkey):
    # Times in hours against a prior in seconds, or an indicator not normalised to its
    # healthy level, ran silently before (a median RUL of 9180 "hours" for a 0.22 h truth).
    t, h = _history(getkey(), 1e9, 1000.0, 1.0, 0.05, stop=2000.0)
    prior = _prior(3000.0, 1000.0, 1.0, 0.05)
    fast = {"num_samples": 5, "num_warmup": 5, "num_chains": 1}
    cases = ((t / 3600.0, h, "median onset .* the record's age"),
             (t, 20.0 * h, r"healthy level is 20\.\d, 6\.0 prior standard deviations"))
    for tt, hh, phrase in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            with pytest.warns(UserWarning, match=phrase):
                jb.run_two_stage(tt, hh, prior=prior, key=getkey(), **fast)
            with pytest.warns(UserWarning, match="unit 1: .*" + phrase):
                jb.run_two_stage_batch([t, tt], [h, hh], prior=prior, key=getkey(), **fast)
    with warnings.catch_warnings():  # and data in the prior's unit pass without one
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("error", UserWarning)
        jb.run_two_stage(t, h, prior=prior, key=getkey(), **fast)
    # A unit that never rose is not a failure (warned before the fit: the infinite
    # smoothing then stops it, so that no sampler compiles here).
    rising = _history(getkey(), 500.0, 1500.0, 1.0, 0.05, stop=2000.0)[1]
    with pytest.warns(UserWarning, match="B ends at 1.0.x its healthy level") as caught:
        with pytest.raises(ValueError, match="smoothing must be finite"):
            jb.fit_population([t, t], [rising, h], ["a", "a"], key=getkey(),
                              units=["A", "B"], smoothing=np.inf)
    assert len(caught) == 1  # and not the one that rose
    # A list of names is the tuple `Propagation.names` is.
    listed = jb.TwoStagePrior(list(prior.names), prior.mean, prior.cov)
    assert listed.names == jb.Propagation().names
    with pytest.raises(ValueError, match=r"pass propagation=jb.Propagation\('paris'\)"):
        names = jb.Propagation("paris").names
        jb.run_two_stage(t, h, key=getkey(), prior=jb.TwoStagePrior(
            names, np.append(prior.mean[:4], [3.0, prior.mean[4]]), np.eye(6) * 0.1))

def test_prognostic_metrics_refuse_what_has_no_score():
    with pytest.raises(ValueError, match="no units to score"):
        jb.phm2012_score([], [])
    with pytest.raises(ValueError, match="no units to score"):
        jb.phm2012_score({}, {})
    for horizon in (np.nan, -1.0, 0.0):
        with pytest.raises(ValueError, match="horizon must be"):
            jb.phm2012_point_estimate([1.0, 2.0], horizon=horizon)
    with pytest.raises(ValueError, match="non-empty and finite"):
        jb.prognosis.alpha_lambda(10.0, [])
    with pytest.raises(ValueError, match="non-empty and finite"):
        jb.prognosis.alpha_lambda(10.0, [9.0, np.nan])
    for true in (0.0, -5.0):
        with pytest.raises(ValueError, match="true_rul must be > 0"):
            jb.prognosis.relative_accuracy(true, 1.0)
    # and the values they give are the formulas'
    assert jb.prognosis.relative_accuracy(10.0, 8.0) == pytest.approx(0.8, abs=1e-15)
    assert jb.prognosis.alpha_lambda(10.0, [7.0, 8.0, 11.0, 12.5])["probability_mass"] == 0.5

def test_block_average_aligned_on_the_end_keeps_the_last_sample():
    x = np.arange(33.0)
    t = 10.0 * x
    tb, xb = jb.block_average(x, t, 10, align="end")
    assert tb[-1] == t[-1] and xb[-1] == pytest.approx(np.mean(x[-10:]))
    ts, _ = jb.block_average(x, t, 10)
    assert ts[-1] == t[29]
    with pytest.raises(ValueError, match="align"):
        jb.block_average(x, t, 10, align="middle")


def test_posterior_samples_share_one_float64_dtype_from_float32_draws():
    # Without x64 NUTS draws float32; every sample of the posterior, beta included, and
    # the RUL come back as float64 arrays (one dtype to compare and save).
    from jaxbearing.prognosis._two_stage import summarise

    names = jb.Propagation().names
    rng = np.random.default_rng(0)
    z = rng.normal(size=(2, 50, len(names))).astype(np.float32) + np.log(
        [3000.0, 500.0, 1.0, 0.05, 0.5][: len(names)]).astype(np.float32)
    beta = rng.normal(size=(2, 50)).astype(np.float32)
    post = summarise(z, beta, np.zeros((2, 50), bool), rng.normal(size=(2, 50)), names, 2500.0)
    assert {v.dtype for v in post.samples.values()} == {np.dtype(np.float64)}
    assert post.rul.dtype == np.float64
