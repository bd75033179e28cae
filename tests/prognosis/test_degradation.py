"""The vmapped degradation sweep: equal to single simulations, healthy at zero size, RMS
rising with the spall; spall-length conversions; input errors."""

import dataclasses

import jax
import numpy as np
import pytest
from helpers import CWRU, FS, RPM

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)


def test_spall_angle_uses_the_ball_centre_radius():
    L = 1e-3
    db, dp = float(CWRU.ball_diameter), float(CWRU.pitch_diameter)
    assert float(jb.spall_angle("outer", L, CWRU)) == pytest.approx(L / ((dp + db) / 2))
    assert float(jb.spall_angle("inner", L, CWRU)) == pytest.approx(L / ((dp - db) / 2))
    assert float(jb.spall_angle("ball", L, CWRU)) == pytest.approx(L / (db / 2))
    fault = jb.make_spall("inner", L, 5e-6, CWRU)
    assert isinstance(fault, jb.InnerRaceFault) and fault.depth == 5e-6
    with pytest.raises(ValueError, match="fault kind"):
        jb.spall_angle("cage", L, CWRU)


def test_batch_equals_single_runs_and_zero_size_is_healthy(getkey):
    key = getkey()
    lengths = np.array([0.0, 0.3e-3, 1.0e-3])  # 1 mm: cap 26.2 um > the nominal 20 um
    model = jb.BearingModel.default(CWRU)
    deg = jb.simulate_degradation(model, OPERATING, lengths, 20e-6, duration=0.02, fs=FS,
                                  key=key, keep_signals=True)
    assert deg.ok.all()
    keys = jax.random.split(key, lengths.size)
    for i, length in enumerate(lengths):
        m = dataclasses.replace(model, faults=(jb.make_spall("outer", length, 20e-6, CWRU),))
        single = np.asarray(jb.simulate(m, OPERATING, duration=0.02, fs=FS,
                                        key=keys[i]).acceleration)
        # Rounding differs under vmap (vectorised transcendental functions): measured
        # 4.3e-8 of the healthy member's own peak, which is ~1000 times smaller than the
        # faulty ones'; 1e-7 relative.
        assert np.max(np.abs(deg.acceleration[i] - single)) <= 1e-7 * np.max(np.abs(single))
    healthy = np.asarray(jb.simulate(model, OPERATING, duration=0.02, fs=FS,
                                     key=keys[0]).acceleration)
    assert np.max(np.abs(deg.acceleration[0] - healthy)) <= 1e-7 * np.max(np.abs(healthy))
    # A spall raises RMS and kurtosis far above the healthy bearing's.
    rms, kurt = deg.features["rms"], deg.features["kurtosis"]
    assert rms[1] > 20 * rms[0] and rms[2] > rms[1]
    assert kurt[1] > 5.0
    # Effective depth: the curvature cap of a 0.3 mm outer-race spall (the 7.94 mm ball
    # touching both edges of the gap in the concave race), then the nominal depth.
    rb = float(CWRU.ball_diameter) / 2
    ro = float(CWRU.pitch_diameter) / 2 + rb
    h = 0.15e-3 / ro
    cap = ro * np.cos(h) - np.sqrt(rb**2 - (ro * np.sin(h)) ** 2) - (ro - rb)
    assert cap == pytest.approx(0.15e-3**2 / (2 * rb) * (1 - rb / ro), rel=1e-3)  # small h
    assert deg.effective_depth[1] == pytest.approx(cap, rel=1e-9)
    assert deg.effective_depth[2] == pytest.approx(20e-6)


def test_degradation_input_errors(getkey):
    model = jb.BearingModel.default(CWRU)
    kw = dict(duration=0.01, fs=FS, key=getkey())
    with pytest.raises(ValueError, match=">= 0 m"):
        jb.simulate_degradation(model, OPERATING, [-1e-3, 1e-3], 1e-5, **kw)
    with pytest.raises(ValueError, match="NaN"):
        jb.simulate_degradation(model, OPERATING, [0.0, np.nan], 1e-5, **kw)
    with pytest.raises(ValueError, match="circumference"):
        jb.simulate_degradation(model, OPERATING, [0.0, 0.2], 1e-5, **kw)
    with pytest.raises(ValueError, match="fault kind"):
        jb.simulate_degradation(model, OPERATING, [0.0, 1e-3], 1e-5, kind="cage", **kw)
    with pytest.raises(ValueError, match="1-D sequence"):
        jb.simulate_degradation(model, OPERATING, [1e-3], 1e-5, **kw)
    # simulate's own checks on the concrete model, which inside the traced batch would
    # only come back as ok = False: a step too coarse for the model's stiffest mode ...
    with pytest.raises(ValueError, match="too coarse"):
        jb.simulate_degradation(model, OPERATING, [0.0, 1e-3], 1e-5,
                                config=jb.SimulationConfig(dt_max=1e-4), **kw)
    # ... and its warnings: a sampling rate below twice the resonance (~15 kHz here)
    with pytest.warns(jb.ImplausibleInputWarning, match="resonance"):
        jb.simulate_degradation(model, OPERATING, [0.0, 1e-3], 1e-5, duration=0.002,
                                fs=12_000.0, key=getkey())
