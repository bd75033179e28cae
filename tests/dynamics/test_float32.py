"""`SimulationConfig(dtype="float32")`: the deviation coordinates it integrates are exact
(float64 to rounding), only per-member kinematics stay float64 inside its loop, and its
records follow float64's to the accuracy float32 allows (measured tolerances, written in
each test)."""

import dataclasses

import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, FS

import jaxbearing as jb
from jaxbearing.dynamics._simulate import CHUNK_STEPS, piece_time
from jaxbearing.dynamics._support import SupportReference
from jaxbearing.dynamics._vector_field import from_deviations, to_deviations


DURATION = 289 / FS  # 289 samples: two float32 pieces of 145, the last one cut by one
F32 = jb.SimulationConfig(dtype="float32", save_states=True)
F64 = jb.SimulationConfig(save_states=True)
# an origin with the resonator 40 nm off the pedestal (o4 != o3), as a user's y0 may be
ORIGIN = jnp.asarray([1e-7, -3.4e-4, -1e-7, -3.2e-4, -3.2004e-4])


def _faulty(slip=0.015):
    base = jb.BearingModel.default(CWRU, (jb.OuterRaceFault(0.05, 5e-6),
                                          jb.InnerRaceFault(0.03, 4e-6),
                                          jb.BallFault(0.02, 4e-6, ball=2)))
    return dataclasses.replace(base, params=dataclasses.replace(base.params, slip=slip))


def _healthy():
    return dataclasses.replace(_faulty(), faults=())


def _varying(t1=DURATION):
    """A speed ramp and a load profile: the support table has 16 nodes."""
    return jb.OperatingConditions(jb.PiecewiseLinear([0.0, t1], [25.0, 35.0]),
                                  jb.PiecewiseLinear([0.0, t1], [800.0, 1300.0]))


def _field(model, operating, key):
    slip = jb.SlipTable.draw(CWRU.n_balls, key=key)
    support, ok = SupportReference.tabulate(model, operating, slip)
    assert bool(ok)
    return model.vector_field(operating, slip, support)


def _near(origin, rng):
    return jnp.concatenate([origin + rng.normal(0, 2e-6, 5), rng.normal(0, 1e-3, 5)])


def test_deviation_coordinates_are_exact_in_float64(getkey):
    """The field in deviations is the same ODE: at random states near the origin and at
    several times, its derivative is the linear map of `to_deviations` applied to the
    absolute field's derivative (to rounding: tolerances below), and the map inverts
    exactly. The origin's resonator sits 40 nm off the pedestal, so the offsets the
    deviations carry are all exercised."""
    model, operating = _faulty(), _varying()
    field = _field(model, operating, getkey())
    rng = np.random.default_rng(0)
    shifted = field.in_deviations(ORIGIN)
    for t in (0.0, 0.0013, 0.0041):
        y = _near(ORIGIN, rng)
        z = to_deviations(y, ORIGIN)
        np.testing.assert_allclose(from_deviations(z, ORIGIN), y, rtol=0, atol=1e-18)
        want = to_deviations(field(t, y), jnp.zeros(5))  # the map's linear part
        got = shifted(t, z)
        # displacements' rates to rounding; accelerations to 1e-9 m/s^2 (the forces are
        # ~1000 N on ~1 kg, so that is 1e-12 of the terms that cancel)
        np.testing.assert_allclose(got[:5], want[:5], rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(got[5:], want[5:], rtol=1e-9, atol=1e-9)
        # and not trivially: the absolute field at the deviations is far off
        assert np.max(np.abs(np.asarray(field(t, z) - want))) > 1.0


def test_float32_kinematics_hold_late_in_a_run(getkey):
    """At t = 1.5 s under a load ramp (900 -> 1100 N over 2 s) and a speed ramp, the
    float32 field's derivative is float64's to 0.05 m/s^2 in every acceleration
    (measured 0.02); with the angles and the load's window average computed in float32
    it was 0.44 m/s^2 on the shaft (the average's cancellation: 7e-3 N of 1500 N s)."""
    model = _faulty()
    operating = jb.OperatingConditions(jb.PiecewiseLinear([0.0, 2.0], [25.0, 35.0]),
                                       jb.PiecewiseLinear([0.0, 2.0], [900.0, 1100.0]))
    field = _field(model, operating, getkey()).in_deviations(ORIGIN)
    f32 = field.astype(jnp.float32)
    rng = np.random.default_rng(1)
    for t in (1.5, 1.5 + 3.3e-7, 1.73):
        z = to_deviations(_near(ORIGIN, rng), ORIGIN)
        want = np.asarray(field(t, z))
        got = np.asarray(f32(jnp.asarray(t), z.astype(jnp.float32)))
        assert got.dtype == np.float32
        np.testing.assert_allclose(got[:5], want[:5], rtol=1e-6)
        assert np.max(np.abs(got[5:] - want[5:])) < 0.05, np.abs(got[5:] - want[5:])


def test_only_per_member_kinematics_are_float64_in_the_loop(getkey):
    """Inside the integration (diffrax's loop in each float32 piece; each piece's set-up,
    once per piece, re-bases its origin in float64) of a batch of 3 with every fault kind
    and a speed and load profile of 2 knots, every float64 value has at most one number
    per member and knot: the kinematics (angles, the profiles' integrals, load, support
    point). A float64 value per ball (3 x 9) or per state would cost float64's speed."""
    batch = 3

    def member(w):
        return _faulty(), _varying()

    models, ops = jax.vmap(member)(jnp.arange(batch))
    keys = jax.random.split(getkey(), batch)
    jaxpr = jax.make_jaxpr(lambda m, o, k: jb.simulate_batch(
        m, o, duration=0.001, fs=FS, key=k,
        config=jb.SimulationConfig(dtype="float32")).acceleration)(models, ops, keys)
    sizes, loops = [], []

    def walk(jaxpr, in_scan, in_loop):
        for eqn in jaxpr.eqns:
            scan = in_scan or eqn.primitive.name == "scan"
            loop = in_loop or (in_scan and eqn.primitive.name == "while")
            loops.append(loop)
            for v in eqn.outvars if in_loop else ():
                if getattr(v.aval, "dtype", None) == jnp.float64:
                    sizes.append(int(np.prod(v.aval.shape)))
            for sub in jax.extend.core.jaxprs_in_params(eqn.params):
                walk(sub, scan, loop)

    walk(jaxpr.jaxpr, False, False)
    assert any(loops) and sizes  # the loop was found, and it has its kinematics
    assert max(sizes) <= batch * 2, max(sizes)


@pytest.mark.parametrize("model, operating, record_tol, rms_tol", [
    pytest.param(_faulty(), _varying(), 2e-3, 1e-4, id="spalls-ramps"),
    # 1000x weaker: in absolute coordinates float32 gave 120-170 % here
    pytest.param(_healthy(), jb.OperatingConditions.constant(29.95, 1000.0), 2e-2, 2e-3,
                 id="healthy-constant"),
])
def test_float32_records_follow_float64(getkey, model, operating, record_tol, rms_tol):
    """Over two float32 pieces, float32's record differs from float64's by `record_tol`
    of its RMS (measured: 2e-4 to 8e-4 with spalls, 0.3-0.6 % healthy), its RMS by
    `rms_tol`, and its states by 1e-3 of their range (measured 2e-4)."""
    assert round(DURATION * FS) * 21 > CHUNK_STEPS  # the pieces' join is inside the record
    key = getkey()
    a, b = (jb.simulate(model, operating, duration=DURATION, fs=FS, key=key, config=c)
            for c in (F64, F32))
    assert bool(a.ok) and bool(b.ok)
    assert b.acceleration.dtype == jnp.float64 and b.states.dtype == jnp.float64
    x, y = np.asarray(a.acceleration), np.asarray(b.acceleration)
    rms = np.sqrt(np.mean(x ** 2))
    rel = np.sqrt(np.mean((x - y) ** 2)) / rms
    assert rel < record_tol, rel
    assert abs(np.sqrt(np.mean(y ** 2)) / rms - 1) < rms_tol
    sa, sb = np.asarray(a.states), np.asarray(b.states)
    span = np.ptp(sa, axis=0)
    assert np.all(np.max(np.abs(sa - sb), axis=0) <= 1e-3 * span + 1e-15), (
        np.max(np.abs(sa - sb), axis=0) / span)


def test_float32_from_a_given_state(getkey):
    """From a user's `y0` off equilibrium with the resonator 40 nm off the pedestal (the
    deviations' origin then has o4 != o3): float32 follows float64 to 2e-3 of the RMS,
    and the first sample, the accelerometer at y0, to 1e-5 of it (measured 1.3e-7; 3.9
    with the resonator's offset from the pedestal dropped)."""
    model, operating = _faulty(), jb.OperatingConditions.constant(29.95, 1000.0)
    static = jb.simulate(model, operating, duration=16 / FS, fs=FS, key=getkey(),
                         config=F64).states[0]
    y0 = static.at[4].add(4e-8).at[1].add(1e-7)
    key = getkey()
    a, b = (jb.simulate(model, operating, duration=0.004, fs=FS, key=key, config=c, y0=y0)
            for c in (F64, F32))
    x, y = np.asarray(a.acceleration), np.asarray(b.acceleration)
    rms = np.sqrt(np.mean(x ** 2))
    assert np.sqrt(np.mean((x - y) ** 2)) / rms < 2e-3
    assert abs(x[0] - y[0]) / rms < 1e-5
    np.testing.assert_allclose(np.asarray(b.states[0]), np.asarray(y0), rtol=0, atol=1e-12)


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


def test_float32_settings_are_checked():
    """Any spelling of float32 is accepted; other dtypes and float32 with an adaptive
    controller (whose error estimate meets float32's rounding) are refused by name."""
    import diffrax

    for spelling in ("float32", np.float32, jnp.float32, np.dtype("float32")):
        assert jb.SimulationConfig(dtype=spelling).dtype == "float32"
    with pytest.raises(ValueError, match="dtype must be"):
        jb.SimulationConfig(dtype="float16")
    with pytest.raises(ValueError, match="fixed grid only"):
        jb.SimulationConfig(dtype="float32",
                            stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-12))


def test_float32_origin_follows_the_state(getkey):
    """Started from the static state under 1300 N but loaded with 1000 N, the pedestal
    settles 97 um from where it started. Float32 measures its deviations from each
    piece's start, so over the last 4 ms of 12 its record follows float64's to 1e-4 of
    the RMS (measured 3.2e-5; with the deviations taken from the initial state for the
    whole run, 4.2e-4)."""
    model = _healthy()
    y0 = jb.simulate(model, jb.OperatingConditions.constant(29.95, 1300.0),
                     duration=16 / FS, fs=FS, key=getkey(), config=F64).states[0]
    operating = jb.OperatingConditions.constant(29.95, 1000.0)
    key = getkey()
    a, b = (jb.simulate(model, operating, duration=0.012, fs=FS, key=key, y0=y0,
                        config=jb.SimulationConfig(dtype=d)) for d in ("float64", "float32"))
    x, y = np.asarray(a.acceleration)[384:], np.asarray(b.acceleration)[384:]
    assert np.sqrt(np.mean((x - y) ** 2)) / np.sqrt(np.mean(x ** 2)) < 1e-4


def test_piece_time_is_float64_seconds_late_in_a_run():
    """The field's time in float32 pieces: the piece's float64 start plus the float32
    step count, so a stage 1.5 s into a run is at its own time (float32
    seconds would put it up to 1/16 of a step off; the step count keeps it to 2.4e-4)."""
    dt = 1.0 / (48_000.0 * 21)
    start = 1.5 - 1.5 % (4095 * dt)  # a piece's start near 1.5 s
    for n, c in ((0, 0.0), (17, 0.161), (4094, 0.98), (4094, 1.0)):
        tau = jnp.float32(n) + jnp.float32(c)
        t = piece_time(start, tau, dt)
        assert t.dtype == jnp.float64
        assert abs(float(t) - (start + (n + c) * dt)) < 1e-9 * dt + 2.5e-4 * dt * (n > 0)
        naive = float(jnp.float32(start) + jnp.float32((n + c) * dt))
        assert c == 0.0 or abs(naive - (start + (n + c) * dt)) > 1e-3 * dt
