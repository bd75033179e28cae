"""`simulate_batch`: the batch integrated as one ODE of shape (10, batch) gives the records
of `jax.vmap(simulate)`, member by member, with its own result codes and derivatives."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, FS

import jaxbearing as jb


DURATION = 0.004
B = 3


def _member(p):
    """One member: every kind of fault at once, its own parameters, a speed ramp and a
    load profile (the interpolated paths of the batch-last layout)."""
    base = jb.BearingModel.default(CWRU)
    params = dataclasses.replace(base.params, kr=p["kr"], kb=p["kb"], c=p["c"],
                                 slip=p["slip"])
    faults = (jb.OuterRaceFault(p["width"], 5e-6), jb.InnerRaceFault(0.03, p["depth"]),
              jb.BallFault(0.02, 4e-6, ball=2))
    model = dataclasses.replace(base, params=params, faults=faults)
    speed = jb.PiecewiseLinear([0.0, 0.002, DURATION], p["fr"] * jnp.array([1.0, 1.1, 1.3]))
    load = jb.PiecewiseLinear([0.0, 0.003], jnp.array([900.0, 1200.0]) * p["load"])
    return model, jb.OperatingConditions(speed, load)


PARAMS = {
    "kr": jnp.array([4.5e9, 5.0e9, 5.5e9]), "kb": jnp.array([9e9, 9.5e9, 1e10]),
    "c": jnp.array([0.5e-6, 1e-6, 2e-6]), "slip": jnp.array([0.01, 0.02, 0.015]),
    "width": jnp.array([0.04, 0.05, 0.06]), "depth": jnp.array([3e-6, 5e-6, 8e-6]),
    "fr": jnp.array([25.0, 29.95, 35.0]), "load": jnp.array([0.8, 1.0, 1.2]),
}


CONFIG = jb.SimulationConfig(save_states=True)


def test_batch_equals_vmapped_simulate_member_by_member(getkey):
    keys = jax.random.split(getkey(), B)
    noise = jnp.array([0.0, 0.5, 1.0])
    params = dict(PARAMS, kr=PARAMS["kr"].at[2].set(jnp.nan))  # member 2 is invalid

    def one(p, k, s):
        m, op = _member(p)
        return jb.simulate(m, op, duration=DURATION, fs=FS, key=k, noise_std=s,
                           config=CONFIG)

    # Under jit, as in a swarm, the NaN is traced: flagged per member, never raised.
    @jax.jit
    def run(params, keys, noise):
        model, operating = jax.vmap(_member)(params)
        return jb.simulate_batch(model, operating, duration=DURATION, fs=FS, key=keys,
                                 noise_std=noise, config=CONFIG)

    reference = jax.jit(jax.vmap(one))(params, keys, noise)
    batch = run(params, jax.random.key_data(keys), noise)  # legacy uint32 keys, the same
    n = round(DURATION * FS)
    assert batch.acceleration.shape == (B, n) and batch.states.shape == (B, n, 10)
    ref, got = np.asarray(reference.acceleration), np.asarray(batch.acceleration)
    # Rounding only: the same arithmetic, summed in another order.
    assert np.max(np.abs(got[:2] - ref[:2])) <= 1e-9 * np.max(np.abs(ref[:2]))
    ref_y, got_y = np.asarray(reference.states[:2]), np.asarray(batch.states[:2])
    scale = np.max(np.abs(ref_y), axis=(0, 1))
    assert np.all(np.max(np.abs(got_y - ref_y), axis=(0, 1)) <= 1e-9 * scale)
    # The members differ (a batch of one signal would pass trivially) ...
    assert np.std(ref[1] - ref[0]) > 1e-3 * np.std(ref[0])
    # ... and the invalid member is flagged, as by simulate, and leaves the others whole.
    invalid = jb.RESULTS.invalid_parameters
    assert np.asarray(reference.result == invalid).tolist() == [False, False, True]
    assert np.asarray(batch.result == invalid).tolist() == [False, False, True]
    assert np.asarray(batch.ok).tolist() == [True, True, False]
    np.testing.assert_array_equal(np.asarray(batch.equilibrium_ok),
                                  np.asarray(reference.equilibrium_ok))


def test_batch_derivative_equals_vmapped_derivative(getkey):
    keys = jax.random.split(getkey(), 2)
    kr = jnp.array([4.5e9, 5.5e9])

    def member(k):
        base = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6),))
        model = dataclasses.replace(base, params=dataclasses.replace(base.params, kr=k))
        return model, jb.OperatingConditions.constant(29.95, 1000.0)

    # Members are independent, so the gradient of the sum is each member's derivative.
    def power_batch(kr):
        m, _ = jax.vmap(member)(kr)
        shared = jb.OperatingConditions.constant(29.95, 1000.0)  # one profile for all
        x = jb.simulate_batch(m, shared, duration=0.001, fs=FS, key=keys).acceleration
        return jnp.sum(jnp.mean(x**2, axis=1))

    def power_vmap(kr):
        def one(k, key):
            x = jb.simulate(*member(k), duration=0.001, fs=FS, key=key).acceleration
            return jnp.mean(x**2)
        return jnp.sum(jax.vmap(one)(kr, keys))

    got, ref = jax.grad(power_batch)(kr), jax.grad(power_vmap)(kr)
    assert np.all(np.abs(np.asarray(ref)) > 0) and ref[0] != ref[1]
    np.testing.assert_allclose(np.asarray(got), np.asarray(ref), rtol=1e-7)


def test_batch_input_errors(getkey):
    model, operating = jax.vmap(_member)(PARAMS)
    key = getkey()
    with pytest.raises(ValueError, match="batch of PRNG keys"):
        jb.simulate_batch(model, operating, duration=DURATION, fs=FS, key=key)
    short, _ = jax.vmap(_member)({k: v[:2] for k, v in PARAMS.items()})
    with pytest.raises(ValueError, match=r"has shape \(2,\).*leading batch axis"):
        jb.simulate_batch(short, operating, duration=DURATION, fs=FS,
                          key=jax.random.split(key, B))
    # a profile with a batch axis is refused outside vmap (it is not batch-last)
    with pytest.raises(ValueError, match="evaluated inside jax.vmap"):
        operating.speed_hz(0.001)
    # a concrete NaN member is refused up front, by name (traced ones are flagged)
    bad, _ = jax.vmap(_member)(dict(PARAMS, kr=PARAMS["kr"].at[1].set(jnp.nan)))
    with pytest.raises(ValueError, match="kr must be finite"):
        jb.simulate_batch(bad, operating, duration=DURATION, fs=FS,
                          key=jax.random.split(key, B))
    with pytest.raises(ValueError, match=r"y0 must have shape \(10,\) or \(3, 10\)"):
        jb.simulate_batch(model, operating, duration=DURATION, fs=FS,
                          key=jax.random.split(key, B), y0=jnp.zeros((2, 10)))
    with pytest.raises(ValueError, match="noise_std"):
        jb.simulate_batch(model, operating, duration=DURATION, fs=FS,
                          key=jax.random.split(key, B), noise_std=jnp.ones(2))
