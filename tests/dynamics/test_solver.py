"""`UnrolledTsit5` is diffrax's Tsit5 with the stages written out: the same steps, dense
output and derivatives to rounding, and fifth order on an exact solution."""

import dataclasses
import functools

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbearing as jb
from jaxbearing.dynamics._support import SupportReference


@functools.lru_cache
def _field_at(kr: float):
    return _bearing_field(jnp.asarray(kr))


def _bearing_field(kr):
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    model = dataclasses.replace(model, params=dataclasses.replace(model.params, kr=kr))
    operating = jb.OperatingConditions.constant(29.95, 1000.0)
    slip = jb.SlipTable.draw(9, key=jax.random.key(3))
    support, _ = SupportReference.tabulate(model, operating, slip)
    return model.vector_field(operating, slip, support)


def _solve(solver, kr, n=300, dt=1e-6, ts=None, adjoint=diffrax.RecursiveCheckpointAdjoint()):
    # the field (its static solve) built once per concrete kr; traced kr builds its own
    field = _field_at(float(kr)) if isinstance(kr, float) else _bearing_field(kr)
    # start off equilibrium (shaft 2 um down), so the contacts and the resonator move
    y0 = jnp.zeros(10).at[1].set(-2e-5).at[3].set(-3e-4).at[4].set(-3e-4)
    saveat = diffrax.SaveAt(ts=ts) if ts is not None else diffrax.SaveAt(steps=True)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field), solver, 0.0, n * dt, dt, y0, saveat=saveat,
        stepsize_controller=diffrax.ConstantStepSize(), max_steps=n, adjoint=adjoint)
    return sol.ys


def test_steps_equal_diffrax_tsit5():
    kr = 5.0e9
    ours = np.asarray(_solve(jb.UnrolledTsit5(), kr))
    theirs = np.asarray(_solve(diffrax.Tsit5(), kr))
    # Same arithmetic in another order: rounding only. The displacements reach 2e-5 m
    # and the velocities 1e-2 m/s; 1e-12 relative to each state's range.
    scale = np.max(np.abs(theirs), axis=0)
    assert np.all(scale > 0)
    np.testing.assert_allclose(ours / scale, theirs / scale, rtol=0, atol=1e-12)


def test_dense_output_equals_diffrax_tsit5():
    kr = 5.0e9
    ts = jnp.linspace(0.0, 300e-6, 37)  # between grid points
    ours = np.asarray(_solve(jb.UnrolledTsit5(), kr, ts=ts))
    theirs = np.asarray(_solve(diffrax.Tsit5(), kr, ts=ts))
    scale = np.max(np.abs(theirs), axis=0)
    np.testing.assert_allclose(ours / scale, theirs / scale, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", ["reverse", "forward"])
def test_derivatives_equal_diffrax_tsit5(mode):
    def resonator(solver, adjoint):
        return lambda kr: jnp.sum(_solve(solver, kr, n=150, adjoint=adjoint)[:, 4] ** 2)

    kr = jnp.asarray(5.0e9)
    if mode == "reverse":
        adjoint = diffrax.RecursiveCheckpointAdjoint()
        ours = jax.grad(resonator(jb.UnrolledTsit5(), adjoint))(kr)
        theirs = jax.grad(resonator(diffrax.Tsit5(), adjoint))(kr)
    else:
        adjoint = diffrax.ForwardMode()
        ours = jax.jvp(resonator(jb.UnrolledTsit5(), adjoint), (kr,), (jnp.ones(()),))[1]
        theirs = jax.jvp(resonator(diffrax.Tsit5(), adjoint), (kr,), (jnp.ones(()),))[1]
    assert np.isfinite(float(theirs)) and float(theirs) != 0.0
    assert float(ours) == pytest.approx(float(theirs), rel=1e-9)


def test_fifth_order_on_an_exact_solution():
    # y'' = -w^2 y: y = cos(w t). Halving the step divides the error by 2^5 = 32 (a
    # fourth-order method would give 16); observed 29.3 and 31.3, so the test asks 26-36.
    w = 2 * np.pi * 50.0

    def field(t, y, args):
        return jnp.stack([y[1], -w * w * y[0]])

    errors = []
    for n in (40, 80, 160):
        sol = diffrax.diffeqsolve(diffrax.ODETerm(field), jb.UnrolledTsit5(), 0.0, 0.02,
                                  0.02 / n, jnp.array([1.0, 0.0]),
                                  stepsize_controller=diffrax.ConstantStepSize(),
                                  max_steps=n)
        errors.append(abs(float(sol.ys[-1, 0]) - np.cos(w * 0.02)))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(26 < r < 36 for r in ratios), ratios


def test_simulate_defaults_to_the_unrolled_step():
    assert isinstance(jb.SimulationConfig().solver, jb.UnrolledTsit5)


def test_small_angle_sine_and_cosine_are_exact_to_rounding():
    from jaxbearing.dynamics._vector_field import sincos_small

    # The slip offsets' rotation: Taylor polynomials at d/2 and the double angle (module
    # docstring). Observed max error 2.2e-16 on |d| <= 1 rad and 5.6e-16 on |d| <= 2 rad
    # (two or three roundings); asked 1e-15. Out there, at 3 rad, the cosine is 7e-14 off.
    d = np.linspace(-2.0, 2.0, 40001)
    s, c = sincos_small(jnp.asarray(d))
    assert np.max(np.abs(np.asarray(s) - np.sin(d))) < 1e-15
    assert np.max(np.abs(np.asarray(c) - np.cos(d))) < 1e-15


def test_computed_once_passes_values_and_gives_nan_at_a_non_finite_time():
    from jaxbearing.dynamics._vector_field import computed_once

    tree = (jnp.arange(3.0), jnp.asarray(2.5))
    for t in (0.0, jnp.asarray(1e3)):
        out = jax.jit(computed_once)(tree, t)
        np.testing.assert_array_equal(out[0], tree[0])
        assert float(out[1]) == 2.5
    for t in (jnp.nan, jnp.inf):
        out = jax.jit(computed_once)(tree, t)
        assert np.all(np.isnan(out[0])) and np.isnan(float(out[1]))
    # under vmap over t (a select then), the same; and derivatives pass through
    ts = jnp.array([0.0, jnp.nan, 1.0])
    out = jax.vmap(lambda t: computed_once(tree, t)[1])(ts)
    assert float(out[0]) == 2.5 and np.isnan(float(out[1])) and float(out[2]) == 2.5
    assert float(jax.grad(lambda x: computed_once(x * 3.0, 0.0))(2.0)) == 3.0


def test_adaptive_steps_and_error_estimate_equal_diffrax_tsit5():
    # An adaptive solve uses y_error (b_error): the same accepted and rejected steps and
    # the same solution as diffrax's Tsit5 (observed 3e-14 apart).
    w = 2 * np.pi * 50.0

    def field(t, y, args):
        return jnp.stack([y[1], -w * w * y[0] - 5.0 * y[1] ** 3])

    def solve(solver):
        return diffrax.diffeqsolve(
            diffrax.ODETerm(field), solver, 0.0, 0.05, 1e-4, jnp.array([1.0, 0.0]),
            stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-9),
            saveat=diffrax.SaveAt(ts=jnp.linspace(0.0, 0.05, 11)), max_steps=4096)

    ours, theirs = solve(jb.UnrolledTsit5()), solve(diffrax.Tsit5())
    assert int(ours.stats["num_accepted_steps"]) == int(theirs.stats["num_accepted_steps"])
    assert int(ours.stats["num_rejected_steps"]) == int(theirs.stats["num_rejected_steps"])
    assert int(theirs.stats["num_rejected_steps"]) > 0  # the controller did reject some
    np.testing.assert_allclose(ours.ys, theirs.ys, rtol=0, atol=1e-12)
