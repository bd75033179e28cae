"""Adaptive steps (`SimulationConfig.stepsize_controller`): the same record statistics as
the fixed grid, each member of a batch held to the tolerance, a budget that surfaces as a
result code, and a clear error for a controller that is not adaptive."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxbearing as jb
from jaxbearing.dynamics._simulate import _per_member_norm


FS = 48_000.0
DURATION = 0.02
GEOMETRY = jb.get_bearing("cwru-6205-de")
PID = diffrax.PIDController(rtol=1e-6, atol=1e-12)


def _members():
    """Two members that differ in what sets the step: a spall (impacts every BPFO period)
    and none (a smooth ball-pass vibration), at two speeds."""
    def one(depth, fr):
        model = jb.BearingModel.default(GEOMETRY, faults=(jb.OuterRaceFault(0.05, depth),))
        return model, jb.OperatingConditions.constant(fr, 1000.0)

    return jax.vmap(one)(jnp.array([5e-6, 0.0]), jnp.array([29.95, 25.0]))


def _stats(acc, fr):
    acc = np.asarray(acc)
    rms = np.sqrt(np.mean(acc**2, axis=-1))
    f, ses = jb.squared_envelope_spectrum(acc, FS, band=(1000.0, 20_000.0))
    df = f[1] - f[0]
    line = np.array([float(jb.amplitude_at(f, np.asarray(ses)[i], GEOMETRY.bpfo(fr[i]),
                                           1.5 * df)) for i in range(acc.shape[0])])
    return rms, line


def test_adaptive_batch_matches_the_fixed_grid_per_member():
    model, operating = _members()
    keys = jax.random.split(jax.random.key(0), 2)
    fixed = jb.simulate_batch(model, operating, duration=DURATION, fs=FS, key=keys,
                              config=jb.SimulationConfig())
    cfg = jb.SimulationConfig(dt_max=8e-6, stepsize_controller=PID, max_steps=4.0)
    adaptive = jb.simulate_batch(model, operating, duration=DURATION, fs=FS, key=keys,
                                 config=cfg)
    assert bool(np.all(adaptive.ok)) and bool(np.all(fixed.ok))
    fr = np.array([29.95, 25.0])
    rms_f, line_f = _stats(fixed.acceleration, fr)
    rms_a, line_a = _stats(adaptive.acceleration, fr)
    # The healthy member's record is 1000 times quieter than the spalled one's, and each
    # is held to the tolerance: RMS within 1e-5 and the BPFO line within 0.003 dB of the
    # fixed 1 us grid (measured: 2.5e-6 and 1.1e-6; 0.0006 and 0.0001 dB).
    np.testing.assert_allclose(rms_a, rms_f, rtol=1e-5)
    np.testing.assert_allclose(20 * np.log10(line_a / line_f), 0.0, atol=0.003)
    assert rms_f[1] < 0.01 * rms_f[0]  # the two really differ in loudness


def test_adaptive_run_out_of_steps_is_flagged():
    model = jb.BearingModel.default(GEOMETRY, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    operating = jb.OperatingConditions.constant(29.95, 1000.0)
    # a read grid of 2.1e-5 s, coarser than the fixed grid's stability limit (8.5e-6 s):
    # not refused, since the controller chooses its own steps
    cfg = jb.SimulationConfig(dt_max=2.5e-5, stepsize_controller=PID, max_steps=0.05)
    sig = jb.simulate(model, operating, duration=DURATION, fs=FS, key=jax.random.key(0),
                      config=cfg)
    assert not bool(sig.ok)
    assert sig.result == jb.RESULTS.max_steps_reached


def test_the_batch_norm_is_the_worst_finite_member():
    norm = _per_member_norm(PID, jnp.zeros((10, 64))).norm
    err = jnp.full((10, 64), 1e-3).at[:, 17].set(0.5)
    assert float(norm(err)) == pytest.approx(0.5, rel=1e-12)  # not the batch's RMS, 0.06
    assert float(norm(err.at[:, 3].set(jnp.nan))) == pytest.approx(0.5, rel=1e-12)
    assert _per_member_norm(PID, jnp.zeros(10)) is PID  # one member: as given


@pytest.mark.parametrize("controller", [diffrax.ConstantStepSize(), "pid"])
def test_a_controller_that_is_not_adaptive_is_refused(controller):
    with pytest.raises(ValueError, match="stepsize_controller must be None"):
        jb.SimulationConfig(stepsize_controller=controller)


@pytest.mark.parametrize("budget", [0.0, -1.0, float("nan"), float("inf")])
def test_a_step_budget_that_is_not_a_positive_number_is_refused(budget):
    with pytest.raises(ValueError, match="max_steps must be a finite number > 0"):
        jb.SimulationConfig(stepsize_controller=PID, max_steps=budget)


def test_a_nan_member_leaves_the_others_to_their_tolerance():
    def one(depth, fr):
        return (jb.BearingModel.default(GEOMETRY, faults=(jb.OuterRaceFault(0.05, depth),)),
                jb.OperatingConditions.constant(fr, 1000.0))

    cfg = jb.SimulationConfig(dt_max=8e-6, stepsize_controller=PID)
    keys = jax.random.split(jax.random.key(0), 3)

    @jax.jit
    def run(fr):
        model, operating = jax.vmap(one)(jnp.array([5e-6, 5e-6, 0.0]), fr)
        sig = jb.simulate_batch(model, operating, duration=0.01, fs=FS, key=keys, config=cfg)
        return sig.acceleration, sig.result._value

    clean, ok = run(jnp.array([29.95, 29.95, 25.0]))
    dirty, flags = run(jnp.array([29.95, jnp.nan, 25.0]))
    assert np.all(np.asarray(ok) == jb.RESULTS.successful._value)
    flags = np.asarray(flags)
    assert flags[1] == jb.RESULTS.invalid_parameters._value
    assert flags[0] == flags[2] == jb.RESULTS.successful._value
    # The NaN member is left out of the shared step's error norm: the others keep their
    # tolerance (their steps change, so their records move within it: measured 1.6e-5
    # and 2e-7 of the peak). Without the exclusion its NaN error would make diffrax's
    # `scaled_error < 1` false at every step: every step rejected.
    peak = float(np.max(np.abs(clean)))
    assert np.max(np.abs(np.asarray(dirty)[[0, 2]] - np.asarray(clean)[[0, 2]])) < 1e-4 * peak
