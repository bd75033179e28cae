"""The particle swarm on functions with known optima, determinism, bounds, resumption."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbearing as jb


def sphere(x):
    return jnp.sum(x**2)


def rosenbrock(x):
    return jnp.sum(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)


def rastrigin(x):
    return 10 * x.shape[0] + jnp.sum(x**2 - 10 * jnp.cos(2 * jnp.pi * x))


def _run(fn, d, lo, hi, seed=0, n=25, iters=200, **kw):
    return jb.run_pso(fn, np.full(d, lo), np.full(d, hi), key=jax.random.key(seed),
                      n_iterations=iters, swarm=jb.ParticleSwarm(n_particles=n), chunk=50, **kw)


@pytest.mark.parametrize("fn, lo, hi, optimum", [(sphere, -5.12, 5.12, 0.0),
                                                 (rosenbrock, -2.048, 2.048, 1.0),
                                                 (rastrigin, -5.12, 5.12, 0.0)])
def test_global_optimum_in_two_dimensions(fn, lo, hi, optimum):
    sol = _run(fn, 2, lo, hi, n=50, iters=400)
    assert float(sol.value) < 1e-6
    np.testing.assert_allclose(np.asarray(sol.x), optimum, atol=2e-3)


def test_higher_dimensions_with_the_thesis_settings():
    # The thesis's c1 + c2 = 5 converges early in many dimensions; the tolerances are what
    # 25 particles and 200 iterations reach (measured), each far below a random point.
    assert float(_run(sphere, 6, -5.12, 5.12).value) < 1e-3
    assert float(_run(sphere, 12, -5.12, 5.12).value) < 5e-2
    assert float(_run(rosenbrock, 6, -2.048, 2.048).value) < 5.0
    assert float(_run(rosenbrock, 12, -2.048, 2.048).value) < 20.0
    assert float(_run(rastrigin, 6, -5.12, 5.12).value) < 8.0
    assert float(_run(rastrigin, 12, -5.12, 5.12).value) < 30.0
    rng = np.random.default_rng(0)
    random = np.median([float(rastrigin(jnp.asarray(rng.uniform(-5.12, 5.12, 12))))
                        for _ in range(100)])
    assert random > 150.0


def test_log_space_search_over_decades():
    target = jnp.array([3e7, 2e-6])

    def fn(x):
        return jnp.sum(jnp.log10(x / target) ** 2)

    sol = jb.run_pso(fn, np.array([1e6, 1e-7]), np.array([1e8, 1e-5]), key=jax.random.key(1),
                     n_iterations=150, log_scale=np.array([True, True]), chunk=50)
    np.testing.assert_allclose(np.asarray(sol.x), np.asarray(target), rtol=1e-3)


def test_same_key_same_result_and_history_is_the_true_best():
    a = _run(rastrigin, 4, -5.12, 5.12, seed=3, iters=30)
    b = _run(rastrigin, 4, -5.12, 5.12, seed=3, iters=30)
    c = _run(rastrigin, 4, -5.12, 5.12, seed=4, iters=30)
    assert np.array_equal(np.asarray(a.x), np.asarray(b.x))
    assert np.array_equal(a.history_best, b.history_best)
    assert not np.array_equal(np.asarray(a.x), np.asarray(c.x))
    assert a.history_best.shape == (31,) and a.history_mean.shape == (31,)
    # The reported best is the objective's value at the reported point, and the mean of
    # the first iteration lies above it (a random swarm is not at its best).
    assert a.history_best[-1] == pytest.approx(float(rastrigin(a.x)), rel=1e-12)
    assert a.history_mean[0] > a.history_best[-1]
    assert a.evaluations == 25 * 31


def test_bounds_are_never_violated():
    lo, hi = np.array([-1.0, 2.0, 10.0]), np.array([1.0, 3.0, 1000.0])
    seen = []

    def fn(x):
        jax.debug.callback(lambda v: seen.append(np.asarray(v)), x)
        return jnp.sum(x)  # pushes every particle to the lower bound

    jb.run_pso(fn, lo, hi, key=jax.random.key(0), n_iterations=20,
               log_scale=np.array([False, False, True]))
    positions = np.stack(seen)
    assert positions.shape[0] == 25 * 21
    assert np.all(positions >= lo - 1e-12 * np.abs(lo)) and np.all(positions <= hi * (1 + 1e-12))


def test_resume_continues_from_the_state():
    a = jb.run_pso(sphere, np.full(3, -5.0), np.full(3, 5.0), key=jax.random.key(7),
                   n_iterations=10)
    b = jb.run_pso(sphere, np.full(3, -5.0), np.full(3, 5.0), key=jax.random.key(7),
                   n_iterations=10, state=a.state)
    assert int(b.state.iteration) == 20
    assert b.evaluations == 25 * 21  # no second initial population
    assert float(b.value) <= float(a.value)
    assert b.history_best.shape == (10,) and b.history_best[0] <= a.history_best[-1]


def test_nan_objective_is_penalised_not_propagated():
    def fn(x):
        return jnp.where(x[0] > 0, jnp.nan, jnp.sum((x + 0.5) ** 2))

    sol = jb.run_pso(fn, np.full(2, -1.0), np.full(2, 1.0), key=jax.random.key(0),
                     n_iterations=50)
    assert np.isfinite(float(sol.value)) and float(sol.x[0]) <= 0
    assert float(sol.value) < 1e-3


@pytest.mark.parametrize("lo, hi, message", [
    (np.array([1.0, 0.0]), np.array([0.0, 1.0]), "inverted"),
    (np.array([np.nan, 0.0]), np.array([1.0, 1.0]), "finite"),
    (np.array([0.0]), np.array([1.0, 2.0]), "one length"),
])
def test_bad_bounds_are_rejected(lo, hi, message):
    with pytest.raises(ValueError, match=message):
        jb.run_pso(sphere, lo, hi, key=jax.random.key(0))


def test_log_scale_needs_positive_bounds():
    with pytest.raises(ValueError, match="positive bounds"):
        jb.run_pso(sphere, np.array([-1.0]), np.array([1.0]), key=jax.random.key(0),
                   log_scale=np.array([True]))
