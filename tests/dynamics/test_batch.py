"""Batches: one compiled simulation serves a vmapped batch of parameter sets."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from helpers import CWRU, FS, RPM

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)


def _model(kr, kb, depth):
    base = jb.BearingModel.default(CWRU)
    params = dataclasses.replace(base.params, kr=kr, kb=kb)
    return dataclasses.replace(base, params=params, faults=(jb.OuterRaceFault(0.04, depth),))


def test_vmapped_batch_equals_single_runs_and_compiles_once(getkey):
    key = getkey()
    kr = jnp.linspace(4e9, 6e9, 8)
    kb = jnp.linspace(8e9, 1.1e10, 8)
    depth = jnp.linspace(2e-6, 8e-6, 8)

    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def run(kr, kb, depth):
        return jb.simulate(_model(kr, kb, depth), OPERATING, duration=0.01, fs=FS,
                           key=key).acceleration

    singles = np.stack([np.asarray(run(kr[i], kb[i], depth[i])) for i in range(8)])
    batched = np.asarray(jax.vmap(lambda a, b, c: jb.simulate(
        _model(a, b, c), OPERATING, duration=0.01, fs=FS, key=key).acceleration)(kr, kb, depth))
    assert np.max(np.abs(batched - singles)) <= 1e-10 * np.max(np.abs(singles))
    # The eight runs differ from each other (the test would pass trivially otherwise).
    assert np.min(np.std(singles - singles[0], axis=1)[1:]) > 0


def test_batch_over_operating_conditions(getkey):
    key = getkey()
    speeds = jnp.array([20.0, 25.0, 30.0])
    model = _model(5.0398e9, 9.41e9, 5e-6)

    def run(f):
        op = jb.OperatingConditions(jb.PiecewiseLinear(0.0, f), jb.PiecewiseLinear(0.0, 1e3))
        return jb.simulate(model, op, duration=0.01, fs=FS, key=key).acceleration

    batched = jax.vmap(run)(speeds)
    single = run(speeds[1])
    err = np.max(np.abs(np.asarray(batched[1]) - np.asarray(single)))
    assert err <= 1e-10 * np.max(np.abs(np.asarray(single)))


def test_same_key_same_signal_different_key_different_slip(getkey):
    model = _model(5.0398e9, 9.41e9, 5e-6)
    k = getkey()
    a = jb.simulate(model, OPERATING, duration=0.02, fs=FS, key=k).acceleration
    b = jb.simulate(model, OPERATING, duration=0.02, fs=FS, key=k).acceleration
    c = jb.simulate(model, OPERATING, duration=0.02, fs=FS, key=getkey()).acceleration
    assert np.array_equal(np.asarray(a), np.asarray(b))
    assert not np.allclose(np.asarray(a), np.asarray(c))
