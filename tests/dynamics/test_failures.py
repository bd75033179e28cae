"""Failures are data: each batch member's outcome is named in `Signal.result`, never an
abort of the batch and never a success."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, FS, RPM

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)


def _which(sig, item):
    """Per batch member: is the result `item`?"""
    return np.asarray(sig.result == item).tolist()


def _batch(values, name, model=None, **kw):
    model = model or jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.03, 5e-6),))
    values = jnp.asarray(values, dtype=float)

    @eqx.filter_jit
    @jax.vmap
    def run(v):
        m = dataclasses.replace(model, params=dataclasses.replace(model.params, **{name: v}))
        return jb.simulate(m, OPERATING, duration=0.005, fs=FS, key=jax.random.key(0), **kw)

    return run(values)


def test_unstable_members_are_flagged_not_successful():
    # A tiny resonator mass puts its mode at 1-10 MHz: the 1 us step is unstable. Under
    # vmap the parameters are traced, so only the result code can say so.
    sig = _batch([0.8392, 1e-4, 1e-6], "mr")
    assert np.asarray(sig.ok).tolist() == [True, False, False]
    assert _which(sig, jb.RESULTS.step_too_coarse) == [False, True, True]
    assert bool(jnp.all(jnp.isfinite(sig.acceleration[0])))
    # The healthy member is the single run, untouched by its failing neighbours. Under vmap
    # the equilibrium's Newton iterates as long as its slowest member (here to max_steps),
    # so the start differs at the 1e-16 m level: 1e-7 of the peak (measured 3e-8).
    single = jb.simulate(jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.03, 5e-6),)),
                         OPERATING, duration=0.005, fs=FS, key=jax.random.key(0))
    np.testing.assert_allclose(np.asarray(sig.acceleration[0]),
                               np.asarray(single.acceleration), rtol=0,
                               atol=1e-7 * float(jnp.max(jnp.abs(single.acceleration))))


def test_nan_parameter_flags_only_its_member():
    sig = _batch([5.0398e9, np.nan, 4e9], "kr")
    assert np.asarray(sig.ok).tolist() == [True, False, True]
    assert _which(sig, jb.RESULTS.invalid_parameters) == [False, True, False]


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_nonfinite_and_runaway_states_are_named(dtype):
    """(In float32 the states are deviations from each piece's start, so a runaway is
    seen in the pieces' absolute ends.)"""
    model = jb.BearingModel.default(CWRU)
    # Initial states under vmap are traced: a NaN and a 0.5 m displacement.
    y0s = jnp.zeros((3, 10)).at[1, 5].set(jnp.nan).at[2, 1].set(0.5)

    @jax.vmap
    def run(y0):
        return jb.simulate(model, OPERATING, duration=0.002, fs=FS, key=jax.random.key(0),
                           y0=y0, config=jb.SimulationConfig(dtype=dtype))

    sig = run(y0s)
    assert _which(sig, jb.RESULTS.successful) == [True, False, False]
    assert _which(sig, jb.RESULTS.nonfinite_state) == [False, True, False]
    assert _which(sig, jb.RESULTS.runaway) == [False, False, True]
    assert np.asarray(sig.ok).tolist() == [True, False, False]


def test_concrete_coarse_step_still_raises():
    model = jb.BearingModel.default(CWRU, mr=1e-4)
    with pytest.raises(ValueError, match="too coarse"):
        jb.simulate(model, OPERATING, duration=0.005, fs=FS, key=jax.random.key(0))


def test_nan_or_negative_noise_flags_its_member():
    model = jb.BearingModel.default(CWRU)

    @jax.vmap
    def run(noise):
        return jb.simulate(model, OPERATING, duration=0.002, fs=FS, key=jax.random.key(0),
                           noise_std=noise)

    sig = run(jnp.asarray([0.0, jnp.nan, -1.0]))
    assert _which(sig, jb.RESULTS.invalid_parameters) == [False, True, True]


def test_simulate_runs_under_jit_with_concrete_parameters():
    # Regression: the concrete step check converted traced values to numpy under jax.jit.
    model = jb.BearingModel.default(CWRU)

    @jax.jit
    def rms(depth):
        m = dataclasses.replace(model, faults=(jb.OuterRaceFault(0.03, depth),))
        sig = jb.simulate(m, OPERATING, duration=0.002, fs=FS, key=jax.random.key(0))
        return jnp.sqrt(jnp.mean(sig.acceleration**2)), sig.ok

    value, ok = rms(5e-6)
    assert bool(ok) and float(value) > 0


def test_concrete_batch_flags_a_nan_speed_and_a_too_stiff_member():
    # A concrete batch through simulate_batch: a NaN shaft speed crashed the plausibility
    # check (IndexError), and one member too stiff for the step aborted the whole batch.
    # Now the NaN member is flagged invalid_parameters, the stiff one step_too_coarse with
    # one warning that names it, and the others run.
    model = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.03, 5e-6),))

    def member(rpm, kr):
        m = dataclasses.replace(model, params=dataclasses.replace(model.params, kr=kr))
        return m, jb.OperatingConditions.from_rpm(rpm)

    models, ops = jax.vmap(member)(jnp.asarray([RPM, np.nan, RPM]),
                                   jnp.asarray([model.params.kr, model.params.kr, 5e12]))
    with pytest.warns(UserWarning, match=r"members 2 of 3: integration step .* too coarse"):
        sig = jb.simulate_batch(models, ops, duration=0.003, fs=FS,
                                key=jax.random.split(jax.random.key(0), 3))
    assert _which(sig, jb.RESULTS.successful) == [True, False, False]
    assert _which(sig, jb.RESULTS.invalid_parameters) == [False, True, False]
    assert _which(sig, jb.RESULTS.step_too_coarse) == [False, False, True]
    # Every member too coarse: nothing would run, so it is still refused before compiling.
    stiff, ops3 = jax.vmap(member)(jnp.full(2, RPM), jnp.full(2, 5e12))
    with pytest.raises(ValueError, match="every member: integration step"):
        jb.simulate_batch(stiff, ops3, duration=0.003, fs=FS,
                          key=jax.random.split(jax.random.key(0), 2))
