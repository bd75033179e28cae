"""Fault signatures in the simulated envelope spectrum, non-stationary speed, smoothing
and step convergence (CWRU 6205 drive-end bearing at 1797 rpm)."""

import numpy as np
import pytest
from helpers import (
    CWRU,
    FR,
    FS,
    RESONANCE_BAND,
    RPM,
    envelope_spectrum,
    faulty_model,
    kurtosis,
    rms,
)

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)
FREQS = {k: float(v) for k, v in CWRU.fault_frequencies(FR).items()}


@pytest.fixture(scope="module")
def signals(getkey_module):
    out = {}
    for kind, width in (("outer", 0.03), ("inner", 0.03), ("ball", 0.1)):
        out[kind] = jb.simulate(faulty_model(kind, width=width), OPERATING, duration=1.0,
                                fs=FS, key=getkey_module)
    return out


@pytest.fixture(scope="module")
def getkey_module():
    import jax

    return jax.random.key(1234)


def _largest_line(signal, lo=50.0, hi=500.0):
    f, a = envelope_spectrum(signal)
    peak_f, peak_a = jb.peak_in_band(f, a, lo, hi)
    return float(peak_f), float(peak_a), f, a


def test_outer_race_fault_shows_bpfo(signals):
    peak_f, _, _, _ = _largest_line(signals["outer"])
    assert peak_f == pytest.approx(FREQS["bpfo"], rel=5e-3)


def test_inner_race_fault_shows_bpfi_with_shaft_sidebands(signals):
    peak_f, peak_a, f, a = _largest_line(signals["inner"])
    assert peak_f == pytest.approx(FREQS["bpfi"], rel=5e-3)
    floor = float(np.median(a[(f > 50) & (f < 500)]))
    for side in (FREQS["bpfi"] - FR, FREQS["bpfi"] + FR):
        # A sideband line stands well above the spectral floor (tolerance: 1 bin).
        assert float(jb.amplitude_at(f, a, side, 1.0)) > 10 * floor
    # and the shaft frequency itself modulates the impacts (load-zone passage).
    assert float(jb.amplitude_at(f, a, FR, 1.0)) > 10 * floor


def test_ball_fault_shows_twice_bsf_with_cage_sidebands(signals):
    peak_f, _, f, a = _largest_line(signals["ball"])
    assert peak_f == pytest.approx(2 * FREQS["bsf"], rel=1e-2)
    floor = float(np.median(a[(f > 50) & (f < 500)]))
    for side in (2 * FREQS["bsf"] - FREQS["ftf"], 2 * FREQS["bsf"] + FREQS["ftf"]):
        assert float(jb.amplitude_at(f, a, side, 1.0)) > 10 * floor


@pytest.mark.slow
def test_healthy_bearing_has_no_fault_line(getkey):
    healthy = jb.simulate(jb.BearingModel.default(CWRU), OPERATING, duration=0.5, fs=FS,
                          key=getkey())
    outer = jb.simulate(faulty_model("outer"), OPERATING, duration=0.5, fs=FS,
                        key=getkey())
    f, a_h = envelope_spectrum(healthy)
    _, a_o = envelope_spectrum(outer)
    line_h = float(jb.amplitude_at(f, a_h, FREQS["bpfo"], 2.0))
    line_o = float(jb.amplitude_at(f, a_o, FREQS["bpfo"], 2.0))
    assert line_o > 20 * line_h
    assert kurtosis(outer.acceleration) > kurtosis(healthy.acceleration) + 1.0


def test_speed_ramp_keeps_outer_race_impacts_at_constant_order(getkey):
    # Speed 20 -> 30 Hz over 1 s. In time the BPFO line smears over 72-108 Hz; resampled
    # to shaft angle (order tracking), the impacts sit at the constant order BPFO / fr.
    op = jb.OperatingConditions.ramp(20.0, 30.0, 0.0, 1.0)
    sig = jb.simulate(faulty_model("outer"), op, duration=1.0, fs=FS, key=getkey())
    env = jb.envelope(sig.acceleration, FS, RESONANCE_BAND)
    angle = op.shaft_angle(sig.t)  # exact shaft angle, as a tacho would give
    order = float(CWRU.bpfo_order)
    n = env.shape[0]
    measured = []
    for half in (slice(0, n // 2), slice(n // 2, n)):
        _, x = jb.angular_resample(env[half], angle[half], samples_per_rev=64)
        x = np.asarray(x) - np.mean(x)
        pad = 16 * len(x)
        spec = np.abs(np.fft.rfft(x * np.hanning(len(x)), pad))
        orders = np.fft.rfftfreq(pad, 1.0 / 64)
        band = (orders > 2.0) & (orders < 6.0)
        measured.append(float(orders[band][np.argmax(spec[band])]))
    for m in measured:
        assert m == pytest.approx(order, rel=1e-2)
    # In the time domain the line is not at one frequency: the mean speed differs by 33 %
    # between the halves, and so would BPFO.
    assert abs(measured[0] - measured[1]) / order < 1e-2


@pytest.mark.slow
def test_smooth_switches_converge_to_the_hard_switch(getkey):
    key = getkey()
    model = faulty_model("outer", width=0.05)
    duration = 0.1

    def stats(smoothing):
        m = jb.BearingModel(model.geometry, model.params, model.faults, smoothing)
        sig = jb.simulate(m, OPERATING, duration=duration, fs=FS, key=key)
        return rms(sig.acceleration), kurtosis(sig.acceleration)

    ref_rms, ref_kurt = stats(jb.Smoothing(hard=True))
    errors = []
    # Edges of 32, 8, 2 and 0.5 um (the default, sharpness 1).
    for sharpness in (1 / 64, 1 / 16, 1 / 4, 1.0):
        r, k = stats(jb.Smoothing(sharpness))
        errors.append(max(abs(r / ref_rms - 1), abs(k / ref_kurt - 1)))
    # Measured max(|dRMS|, |dkurtosis|): 0.67, 0.16, 0.013, 0.0018.
    assert errors[-1] < 5e-3
    # Convergence is monotone in the sharpness.
    assert errors[3] <= errors[2] <= errors[1] <= errors[0]
    assert errors[0] > 5e-2  # the softest edges do change the signal: a real check


@pytest.mark.parametrize(
    "kind", ["outer", pytest.param("inner", marks=pytest.mark.slow)])
def test_default_smoothing_is_the_hard_switch_at_every_spall_size(kind, getkey):
    # The goal: within 1 % RMS and 5 % kurtosis of the hard switch over a 0-3 mm
    # degradation sweep (nominal depth length / 30), same step, same slip. Here at 1200 N
    # and three sizes; experiments/smoothing_sweep.py runs the full sweep (worst 0.26 %
    # and 2.2 % on the groups it did not tune on).
    key = getkey()
    geometry = jb.get_bearing("cwru-6205-de")
    lengths = np.array([0.5e-3, 1.5e-3, 3e-3])
    op = jb.OperatingConditions.from_rpm(RPM, 1200.0)
    feats = []
    for smoothing in (jb.Smoothing(), jb.Smoothing(hard=True)):
        model = jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry),
                                smoothing=smoothing)
        deg = jb.simulate_degradation(model, op, lengths, lengths / 30, kind=kind,
                                      duration=0.03, fs=FS, key=key)
        assert deg.ok.all()
        feats.append(deg.features)
    smooth, hard = feats
    np.testing.assert_array_less(np.abs(smooth["rms"] / hard["rms"] - 1), 0.01)
    np.testing.assert_array_less(np.abs(smooth["kurtosis"] / hard["kurtosis"] - 1), 0.05)


@pytest.mark.slow
def test_halving_the_step_changes_rms_and_fault_line_little(getkey):
    key = getkey()
    model = faulty_model("outer")
    out = []
    for dt_max in (1e-6, 0.5e-6):
        sig = jb.simulate(model, OPERATING, duration=0.5, fs=FS, key=key,
                          config=jb.SimulationConfig(dt_max=dt_max))
        f, a = envelope_spectrum(sig)
        line = float(jb.peak_in_band(f, a, 50.0, 500.0)[0])
        out.append((rms(sig.acceleration), line))
    (rms1, line1), (rms2, line2) = out
    assert abs(rms2 / rms1 - 1) < 1e-2
    assert abs(line2 / line1 - 1) < 1e-3
