"""The grid move (`grid_independence_step`) and the units' onset move built on it
(`run_two_stage_batch(onset_cells=...)`): the move must leave its conditional density
invariant and cross a valley that a continuous move does not, and the composed sampler
(NUTS, then the onset move) must sample the unit's posterior. The references are exact:
a two-normal mixture, and quadrature of the unit model's own log density."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpyro.infer.util import log_density
from scipy.stats import norm

import jaxbearing as jb
from jaxbearing.prognosis._grid_move import grid_independence_step
from jaxbearing.prognosis._two_stage import unit_model


# Three independent entries, each a mixture of N(-4, 0.5^2) and N(4, 0.5^2) with its own
# weight of the left mode; between the modes the density falls to e^-32 of the peaks, a
# valley that a random walk of the modes' width does not cross in any test's length.
LEFT = np.array([0.3, 0.7, 0.5])


def _mixture(v):
    left = jnp.log(jnp.asarray(LEFT)) - 0.5 * ((v + 4.0) / 0.5) ** 2
    right = jnp.log1p(-jnp.asarray(LEFT)) - 0.5 * ((v - 4.0) / 0.5) ** 2
    return jnp.logaddexp(left, right)


def _run(start, steps, *, cells=64, outside="stay", key=0):
    move = jax.jit(lambda k, v: grid_independence_step(k, _mixture, v, -8.0, 8.0, cells,
                                                       outside=outside))

    def step(v, k):
        v = move(k, v)
        return v, v

    _, draws = jax.lax.scan(step, jnp.asarray(start, float),
                            jax.random.split(jax.random.key(key), steps))
    return np.asarray(draws)


def test_grid_move_samples_each_entrys_mixture_from_either_mode():
    n = 6000
    for start in (-4.0, 4.0):
        draws = _run(np.full(3, start), n)
        left = (draws < 0).mean(axis=0)
        # Binomial standard error with the independence sampler's small autocorrelation:
        # sqrt(0.25 / 6000) = 0.0065; 0.03 is about 4.5 of them.
        np.testing.assert_allclose(left, LEFT, atol=0.03)
        for i in range(3):
            right = draws[draws[:, i] > 0, i]
            np.testing.assert_allclose(right.mean(), 4.0, atol=0.05)  # sd 0.5 / sqrt(>1800)
            np.testing.assert_allclose(right.std(), 0.5, rtol=0.08)
            # The whole distribution (a proposal of cell centres only, or off by half a
            # cell, keeps the masses and moments but not this): Kolmogorov-Smirnov
            # distance to the exact mixture, 0.009-0.016 over keys 0-2.
            x = np.sort(draws[:, i])
            cdf = (LEFT[i] * norm.cdf((x + 4.0) / 0.5)
                   + (1 - LEFT[i]) * norm.cdf((x - 4.0) / 0.5))
            rank = np.arange(1, n + 1) / n
            assert max(np.max(rank - cdf), np.max(cdf - rank + 1 / n)) < 0.03


def test_grid_move_outside_the_range_stays_or_enters():
    stay = _run(np.array([10.0, -4.0, 4.0]), 200)
    assert np.all(stay[:, 0] == 10.0)  # not moved: another kernel brings it in
    assert np.all(np.abs(stay[:, 1:]) < 8.0)
    enter = _run(np.array([10.0, -4.0, 4.0]), 5, outside="enter")
    assert np.all(np.abs(enter) < 8.0)  # moved in at the first step
    with pytest.raises(ValueError, match="outside must be"):
        grid_independence_step(jax.random.key(0), _mixture, jnp.zeros(3), -8.0, 8.0, 64,
                               outside="never")


# One unit, flat for 10 000 s but for its last two blocks at ln h = 0.35, seen by a prior
# that puts the onset near 15 000 s: the rise has either begun (onset near 9600 s, a short
# propagation) or not (the two blocks are Student-t noise). Quadrature puts 0.42 of the
# mass on an onset already passed. The rise, noise, kappa and beta are held by a prior of
# sd 1e-3, so the posterior is that of (onset, duration), which the quadrature covers.
# The passed mode is about one cell of 128 wide (280 s at half maximum): the move's limit.
T = np.arange(100.0, 10001.0, 100.0)
Y = np.where(T > 9850.0, 0.35, 0.0)
NAMES = jb.Propagation().names
MEAN = np.array([np.log(15000.0), np.log(3000.0), np.log(1.2), np.log(0.1), -3.0])
SD = np.array([0.3, 0.5, 1e-3, 1e-3, 1e-3])
PRIOR = jb.TwoStagePrior(NAMES, MEAN, np.diag(SD**2), beta=(0.0, 1e-3))


@pytest.fixture(scope="module")
def quadrature():
    """P(onset < now), and the RUL's median on either side (onset passed or not; the
    median of the mixture falls in the gap between them), from the model's log density
    on a 801 x 801 grid of (log onset, log duration) over the prior's +- 6 sd."""
    args = (jnp.asarray(T), jnp.asarray(Y), None, jnp.asarray(MEAN),
            jnp.asarray(np.diag(SD)), 0.0, 1e-3)
    kw = {"names": NAMES, "propagation": jb.Propagation(), "smoothing": 50.0,
          "alive_at": T[-1]}

    def lp(lo, ld):
        z = jnp.asarray(MEAN).at[0].set(lo).at[1].set(ld)
        return log_density(unit_model, args, kw, {"z": z, "beta": 0.0})[0]

    g1 = np.linspace(MEAN[0] - 6 * SD[0], MEAN[0] + 6 * SD[0], 801)
    g2 = np.linspace(MEAN[1] - 6 * SD[1], MEAN[1] + 6 * SD[1], 801)
    grid = jax.jit(jax.vmap(jax.vmap(lp, (None, 0)), (0, None)))
    log_p = np.asarray(grid(jnp.asarray(g1), jnp.asarray(g2)), dtype=float)
    p = np.exp(log_p - log_p.max())
    p /= p.sum()
    rul = np.maximum(np.exp(g1)[:, None] + np.exp(g2)[None, :] - T[-1], 0.0)
    passed = np.exp(g1) < T[-1]

    def median(rows):
        r, w = rul[rows].ravel(), p[rows].ravel()
        order = np.argsort(r)
        return float(r[order][np.searchsorted(np.cumsum(w[order]) / w.sum(), 0.5)])

    return float(p[passed].sum()), median(passed), median(~passed)


def test_onset_move_samples_the_units_posterior(quadrature):
    passed, median_passed, median_ahead = quadrature
    assert 0.3 < passed < 0.55  # the case is two-sided, as the comment above says
    post = jb.run_two_stage_batch([T], [np.exp(Y)], prior=PRIOR, key=jax.random.key(0),
                                  num_samples=1000, num_warmup=500, num_chains=4,
                                  smoothing=50.0, onset_cells=128)[0]
    onset = post.samples["onset"].reshape(4, -1)
    per_chain = (onset < T[-1]).mean(axis=1)
    # 4000 draws that jump between the sides every few steps (about 1640 effective: a
    # standard error of 0.012). Over seeds 0-3 the fraction came within 0.025 of the
    # quadrature's, the chains within 0.09 of each other, the medians within 10 % (onset
    # passed: a wide duration) and 3 % (ahead); the bounds are about 1.5x those.
    assert abs(per_chain.mean() - passed) < 0.04, (per_chain, passed)
    assert np.ptp(per_chain) < 0.15, per_chain
    began = post.samples["onset"] < T[-1]
    np.testing.assert_allclose(np.median(post.rul[began]), median_passed, rtol=0.14)
    np.testing.assert_allclose(np.median(post.rul[~began]), median_ahead, rtol=0.06)
    assert not any("r_hat" in w for w in post.warnings), post.warnings


def test_onset_cells_is_checked():
    for bad in (True, 4, 64.0, "64"):
        with pytest.raises(ValueError, match="onset_cells must be an integer >= 8 or None"):
            jb.run_two_stage_batch([T], [np.exp(Y)], prior=PRIOR, key=jax.random.key(0),
                                   onset_cells=bad)


def test_run_two_stage_with_onset_cells_is_the_batch_program():
    # Every setting off its default, so that one not handed on changes the draws.
    kw = {"prior": PRIOR, "key": jax.random.key(3), "num_samples": 40, "num_warmup": 40,
          "num_chains": 2, "smoothing": 50.0, "onset_cells": 16, "target_accept": 0.95,
          "max_tree_depth": 6, "now_fraction": (0.3, 0.95)}
    now = T[-1] + 500.0
    # 40 draws: the diagnostics fail, and run_two_stage issues them (the batch lists them)
    with pytest.warns(RuntimeWarning, match="NUTS diagnostics: "):
        one = jb.run_two_stage(T, np.exp(Y), now=now, **kw)
    batch = jb.run_two_stage_batch([T], [np.exp(Y)], nows=[now], **kw)[0]
    assert one.now == now and one.warnings == batch.warnings and batch.warnings
    np.testing.assert_array_equal(one.samples["onset"], batch.samples["onset"])
    np.testing.assert_array_equal(one.rul, batch.rul)
    for change in ({"target_accept": 0.9}, {"max_tree_depth": 5}, {"now_fraction": None},
                   {"smoothing": 100.0}):  # each reaches the program: other draws
        other = jb.run_two_stage_batch([T], [np.exp(Y)], nows=[now], **{**kw, **change})[0]
        assert not np.array_equal(other.rul, batch.rul), change
    for bad in ({"progress": True}, {"chain_method": "sequential"}):
        with pytest.raises(ValueError, match="onset_cells runs the chains vectorised"):
            jb.run_two_stage(T, np.exp(Y), **kw, **bad)
