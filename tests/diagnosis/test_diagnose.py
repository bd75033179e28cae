"""Diagnosis: real CWRU records with the one default setting, simulated signals, errors."""

import glob

import jax
import numpy as np
import pytest
from helpers import CWRU, FS, RPM, faulty_model

import jaxbearing as jb


def _records(data_dir, pattern):
    paths = sorted(glob.glob(str(data_dir / "cwru" / "12k_drive_end" / pattern)))
    assert paths, pattern
    return [jb.load_cwru(p) for p in paths]


@pytest.mark.parametrize("pattern, expected", [("*IR0*", "inner_race"),
                                               ("*OR0*", "outer_race")])
def test_every_cwru_race_fault_record_is_named_right(data_dir, pattern, expected):
    recs = _records(data_dir, pattern)
    n = min(r.signal.size for r in recs)  # one length: one compiled batch
    results = jb.diagnose_batch(np.stack([r.signal[:n] for r in recs]), 12_000.0,
                                [r.shaft_hz for r in recs], CWRU)
    for rec, res in zip(recs, results):
        assert res.fault == expected, rec.source
        # The comb's fitted speed factor (searched within +-3 %) is within 0.5 % of 1: the
        # lines sit where theory puts them (hand-recorded rpm, MANIFEST: -0.3..+0.4 %).
        assert abs(res.line_deviation_percent) < 0.5
        assert res.p_values[expected] < 1e-6
        assert res.scores[expected] > res.scores["normal"] + 3.0
    # batch == single
    single = jb.diagnose(recs[0].signal[:n], 12_000.0, recs[0].shaft_hz, CWRU)
    assert single.scores == pytest.approx(results[0].scores, rel=1e-9)


def test_cwru_normal_baseline_is_normal(data_dir):
    rec = jb.load_cwru(data_dir / "cwru/normal_baseline/normal_0_97.mat")
    res = jb.diagnose(rec.signal, rec.fs, rec.shaft_hz, CWRU)
    assert res.fault == "normal"
    assert res.fault_frequency_hz is None
    assert min(res.p_values.values()) > res.alpha / 3
    assert max(v for k, v in res.scores.items() if k != "normal") < res.scores["normal"] - 2


def test_simulated_faults_are_diagnosed():
    operating = jb.OperatingConditions.from_rpm(RPM)
    expected = {"outer": "outer_race", "inner": "inner_race", "ball": "ball"}
    for kind, label in expected.items():
        width = 0.1 if kind == "ball" else 0.03
        sig = jb.simulate(faulty_model(kind, width=width), operating, duration=0.5, fs=FS,
                          key=jax.random.key(5), noise_std=0.05)
        res = jb.diagnose(sig.acceleration, FS, RPM / 60, CWRU)
        assert res.fault == label, kind
        # The line within a bin (2 Hz for 0.5 s) and the ball slip (1 %) of theory.
        df = FS / sig.acceleration.shape[0]
        theory = res.theoretical_frequency_hz
        assert abs(res.fault_frequency_hz - theory) <= 1.5 * df + 0.01 * theory


def test_pure_noise_is_normal():
    x = np.random.default_rng(0).normal(size=60_000)
    assert jb.diagnose(x, 12_000.0, 29.95, CWRU).fault == "normal"


@pytest.mark.parametrize(
    "x, fs, shaft, message",
    [
        (np.ones(20_000), 12_000.0, 30.0, "constant"),
        (np.r_[np.ones(10), np.nan, np.ones(20_000)], 12_000.0, 30.0, "NaN"),
        (np.random.default_rng(0).normal(size=2560), 25_600.0, 30.0, "too short"),
        (np.random.default_rng(0).normal(size=20_000), 2_000.0, 30.0, "too low"),
        (np.random.default_rng(0).normal(size=20_000), 12_000.0, -1.0, "shaft speed"),
        (np.zeros((2, 20_000)), 12_000.0, 30.0, "1-D"),
    ],
)
def test_bad_input(x, fs, shaft, message):
    with pytest.raises(ValueError, match=message):
        jb.diagnose(x, fs, shaft, CWRU)


@pytest.mark.parametrize("fs", [12_000.0, 48_000.0])
def test_snapped_min_band_keeps_the_same_kurtogram_bands_eligible(fs):
    # `diagnose` raises its static minimum band width to the next band width of the tree
    # (one compilation for records of slightly different speeds); no band may change sides.
    from jaxbearing.diagnosis._diagnose import snap_min_band
    from jaxbearing.signal._kurtogram import kurtogram_layout

    widths = np.array([w for _, w, _ in kurtogram_layout(fs, 6)])
    for min_band in np.concatenate([np.linspace(1.0, fs / 2, 997), widths, widths + 1e-6]):
        snapped = snap_min_band(float(min_band), fs, 6)
        assert snapped >= min_band - 1e-9
        np.testing.assert_array_equal(widths >= min_band - 1e-9, widths >= snapped - 1e-9)
