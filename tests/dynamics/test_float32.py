"""`SimulationConfig(dtype="float32")`: the deviation coordinates it integrates are exact
(float64 to rounding), its evaluations stay float32, and its records follow float64's to
the accuracy float32 allows (measured tolerances, written in each test)."""

import dataclasses

import equinox as eqx
import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, FS

import jaxbearing as jb
from jaxbearing.dynamics._support import SupportReference
from jaxbearing.dynamics._vector_field import from_deviations, to_deviations


DURATION = 0.005
F32 = jb.SimulationConfig(dtype="float32", save_states=True)
F64 = jb.SimulationConfig(save_states=True)


def _faulty(slip=0.015):
    base = jb.BearingModel.default(CWRU, (jb.OuterRaceFault(0.05, 5e-6),
                                          jb.InnerRaceFault(0.03, 4e-6)))
    return dataclasses.replace(base, params=dataclasses.replace(base.params, slip=slip))


def _varying():
    """A speed ramp and a load profile: the support table has 16 nodes."""
    return jb.OperatingConditions(jb.PiecewiseLinear([0.0, DURATION], [25.0, 35.0]),
                                  jb.PiecewiseLinear([0.0, DURATION], [800.0, 1300.0]))


def _field(model, operating, key):
    slip = jb.SlipTable.draw(CWRU.n_balls, key=key)
    support, ok = SupportReference.tabulate(model, operating, slip)
    assert bool(ok)
    return model.vector_field(operating, slip, support)


def test_deviation_coordinates_are_exact_in_float64(getkey):
    """The field in deviations is the same ODE: at random states near the load's
    equilibrium and at several times, its derivative is the linear map of
    `to_deviations` applied to the absolute field's derivative (to rounding: tolerances
    below), and the map inverts exactly."""
    model, operating = _faulty(), _varying()
    field = _field(model, operating, getkey())
    rng = np.random.default_rng(0)
    origin = jnp.asarray([1e-7, -3.4e-4, -1e-7, -3.2e-4, -3.2e-4])
    shifted = field.in_deviations(origin)
    for t in (0.0, 0.0013, 0.0041):
        y = jnp.concatenate([origin + rng.normal(0, 2e-6, 5), rng.normal(0, 1e-3, 5)])
        z = to_deviations(y, origin)
        np.testing.assert_allclose(from_deviations(z, origin), y, rtol=0, atol=1e-18)
        want = to_deviations(field(t, y), jnp.zeros(5))  # the map's linear part
        got = shifted(t, z)
        # displacements' rates to rounding; accelerations to 1e-9 m/s^2 (the forces are
        # ~1000 N on ~1 kg, so that is 1e-12 of the terms that cancel)
        np.testing.assert_allclose(got[:5], want[:5], rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(got[5:], want[5:], rtol=1e-9, atol=1e-9)
        # and not trivially: the absolute field at the deviations is far off
        assert np.max(np.abs(np.asarray(field(t, z) - want))) > 1.0


def test_float32_evaluations_stay_float32(getkey):
    """No float64 operation inside the float32 vector field (one would cost float64's
    speed): every output of its jaxpr is float32 or an integer, for every fault kind and
    a varying speed and load."""
    base = jb.BearingModel.default(CWRU, (jb.OuterRaceFault(0.05, 5e-6),
                                          jb.InnerRaceFault(0.03, 4e-6),
                                          jb.BallFault(0.02, 4e-6, ball=2)))
    field = _field(base, _varying(), getkey()).in_deviations(jnp.zeros(5))
    field = jax.tree_util.tree_map(
        lambda x: x.astype(jnp.float32) if eqx.is_inexact_array(x) else x, field)
    jaxpr = jax.make_jaxpr(field)(jnp.float32(1e-3), jnp.zeros(10, jnp.float32))

    def dtypes(jaxpr):
        for eqn in jaxpr.eqns:
            yield from (v.aval.dtype for v in eqn.outvars if hasattr(v.aval, "dtype"))
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                yield from dtypes(sub)

    found = set(map(str, dtypes(jaxpr.jaxpr)))
    assert "float64" not in found, found
    assert "float32" in found


@pytest.mark.parametrize("faulty", [True, False])
def test_float32_records_follow_float64(getkey, faulty):
    """Under a speed ramp and a load profile with slip: float32's record differs from
    float64's by at most 2e-3 of its RMS (measured 1.5e-4 to 4e-4 with spalls over
    0.01 s), its RMS by 1e-4, and its states by 1e-3 of their range (measured 2e-4); a
    healthy bearing, whose signal is 1000x weaker, to 2 % (measured 0.3-0.6 %;
    integrated in absolute coordinates, float32 gave 100-170 % there)."""
    model = _faulty() if faulty else dataclasses.replace(_faulty(), faults=())
    key = getkey()
    a, b = (jb.simulate(model, _varying(), duration=DURATION, fs=FS, key=key, config=c)
            for c in (F64, F32))
    assert bool(a.ok) and bool(b.ok)
    assert b.acceleration.dtype == jnp.float64 and b.states.dtype == jnp.float64
    x, y = np.asarray(a.acceleration), np.asarray(b.acceleration)
    rms = np.sqrt(np.mean(x ** 2))
    rel = np.sqrt(np.mean((x - y) ** 2)) / rms
    assert rel < (2e-3 if faulty else 2e-2), rel
    assert abs(np.sqrt(np.mean(y ** 2)) / rms - 1) < (1e-4 if faulty else 2e-3)
    sa, sb = np.asarray(a.states), np.asarray(b.states)
    span = np.ptp(sa, axis=0)
    assert np.all(np.max(np.abs(sa - sb), axis=0) <= 1e-3 * span + 1e-15), (
        np.max(np.abs(sa - sb), axis=0) / span)


def test_float32_batch_equals_vmapped_float32(getkey):
    """`simulate_batch` in float32 gives `vmap(simulate)`'s float32 records: the same
    arithmetic laid out differently, so they differ by float32's rounding alone (5e-4 of
    the RMS at any sample; measured 8e-5)."""
    keys = jax.random.split(getkey(), 3)
    slips = jnp.array([0.01, 0.02, 0.015])

    def one(slip):
        return _faulty(slip), _varying()

    models, ops = jax.vmap(one)(slips)
    cfg = jb.SimulationConfig(dtype="float32")
    batch = jb.simulate_batch(models, ops, duration=DURATION, fs=FS, key=keys, config=cfg)
    each = jax.vmap(lambda m, o, k: jb.simulate(m, o, duration=DURATION, fs=FS, key=k,
                                                config=cfg))(models, ops, keys)
    assert np.all(np.asarray(batch.ok))
    x, y = np.asarray(each.acceleration), np.asarray(batch.acceleration)
    rms = np.sqrt(np.mean(x ** 2, axis=1, keepdims=True))
    assert np.max(np.abs(x - y) / rms) < 5e-4


def test_float32_refuses_a_grid_its_time_cannot_resolve():
    """At 1 us steps float32 time resolves the grid to a tenth of a step up to ~1.6 s:
    2 s is refused with the reason, 1 s is accepted, a coarser step allows longer."""
    model = _faulty()
    op = jb.OperatingConditions.constant(29.95, 1000.0)
    from jaxbearing.dynamics._simulate import check_inputs
    with pytest.raises(ValueError, match="float32 resolves time"):
        check_inputs(model, op, 2.0, FS, jb.SimulationConfig(dtype="float32"))
    check_inputs(model, op, 1.0, FS, jb.SimulationConfig(dtype="float32"))
    check_inputs(model, op, 2.0, FS, jb.SimulationConfig(dtype="float32", dt_max=8e-6))
    with pytest.raises(ValueError, match="dtype must be"):
        jb.SimulationConfig(dtype="float16")
