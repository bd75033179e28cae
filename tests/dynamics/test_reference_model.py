"""The benchmark's NumPy/Numba peer integrates the same model as jaxbearing."""

import math
import pathlib
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, FR

import jaxbearing as jb


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "benchmarks"))
import reference_model as ref  # noqa: E402


def test_reference_vector_field_equals_jax_vector_field():
    model = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    operating = jb.OperatingConditions.constant(FR, 1000.0)
    slip = jb.SlipTable.draw(CWRU.n_balls, key=jax.random.key(0))
    k = ref.pack(model, FR, 1000.0, np.asarray(slip.xi))
    rng = np.random.default_rng(0)
    q, _ = jb.static_equilibrium(model, operating)
    support, _ = jb.SupportReference.tabulate(model, operating, slip)
    for t in rng.uniform(0, 0.05, 20):
        y = np.concatenate([np.asarray(q), np.zeros(5)]) + rng.normal(0, 1e-6, 10)
        expected = np.asarray(model(jnp.asarray(t), jnp.asarray(y), (operating, slip, support)))
        got = np.zeros(10)
        ref.rhs(t, y, k, got)
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_numpy_peer_equals_numba_peer():
    # The SciPy peer's vectorised field (`rhs_numpy`) is the loop (`rhs`) that the test
    # above checks against jaxbearing, at times when a ball crosses the spall too.
    model = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    slip = jb.SlipTable.draw(CWRU.n_balls, key=jax.random.key(2))
    k = ref.pack(model, FR, 1000.0, np.asarray(slip.xi))
    rng = np.random.default_rng(1)
    y0 = ref.static_state(k)
    got = np.zeros(10)
    for t in np.concatenate([rng.uniform(0, 0.05, 50), np.linspace(0.0, 0.01, 2001)]):
        y = y0 + np.concatenate([rng.normal(0, 1e-6, 5), rng.normal(0, 1e-3, 5)])
        ref.rhs(t, y, k, got)
        expected = ref.rhs_numpy(t, y, k)
        np.testing.assert_allclose(expected, got, rtol=1e-9, atol=1e-9 * np.abs(got).max())


def test_reference_integrator_matches_simulate():
    model = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    operating = jb.OperatingConditions.constant(FR, 1000.0)
    key = jax.random.key(1)
    slip = jb.SlipTable.draw(CWRU.n_balls, key=jax.random.split(key)[0])
    k = ref.pack(model, FR, 1000.0, np.asarray(slip.xi))
    # From the static state, kicked so that everything rings.
    y0 = ref.static_state(k) + np.array([0, 0, 0, 0, 0, 0.01, -0.05, 0.02, 0.03, 0.0])
    sig = jb.simulate(model, operating, duration=0.002, fs=48_000.0, key=key, y0=y0)
    a, b, c = ref.tsit5_tableau()
    n_steps = round(0.002 / sig.dt)
    accel = ref.rk_fixed(ref.rhs, y0, k, sig.dt, n_steps, a, b, c)
    fine = np.asarray(jb.decimate(jnp.asarray(accel[:n_steps]), n_steps // sig.t.shape[0]))
    np.testing.assert_allclose(fine, np.asarray(sig.acceleration), rtol=0,
                               atol=1e-8 * np.abs(fine).max())


def test_numpy_diagnosis_reference_matches_jaxbearing(data_dir):
    import diagnose_reference as dref

    rec = jb.load_cwru(data_dir / "cwru/12k_drive_end/12k_Drive_End_IR007_0_105.mat")
    ours = jb.diagnose(rec.signal, rec.fs, rec.shaft_hz, CWRU)
    orders = {k: np.asarray(v).tolist() for k, v in jb.family_orders(CWRU).items()}
    fault, p_values, band = dref.diagnose(rec.signal, rec.fs, rec.shaft_hz, orders)
    assert fault == ours.fault and band == ours.band_hz
    for name, value in p_values.items():  # log p to 1e-6: far in the tail for this record
        assert math.log(value) == pytest.approx(math.log(ours.p_values[name]), rel=1e-6)
