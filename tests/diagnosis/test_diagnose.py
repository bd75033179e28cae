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
        # The simulation runs at the stated speed: the fitted speed factor within the
        # model's own offsets (races: the cage's kinematics, < 0.5 %; ball: its slip,
        # 1 %), not just inside the +-3 % search, and the line where the factor puts it.
        allowed = 0.012 if kind == "ball" else 0.005
        assert abs(res.speed_scale - 1) < allowed, (kind, res.speed_scale)
        assert res.fault_frequency_hz == pytest.approx(
            res.theoretical_frequency_hz * res.speed_scale, rel=1e-9)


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


@pytest.mark.parametrize("fs", [12_000.0, 48_000.0, 1e6])
def test_snapped_min_band_keeps_the_same_kurtogram_bands_eligible(fs):
    # `diagnose` moves its static minimum band width into the middle of the gap between
    # the tree's band widths (one compilation for records of slightly different speeds);
    # no band may change sides of the kurtogram's own test on its computed hi - lo.
    from jaxbearing.diagnosis._diagnose import snap_min_band
    from jaxbearing.signal._kurtogram import kurtogram_layout

    layout = kurtogram_layout(fs, 6)
    nominal = np.array([w for _, w, _ in layout])
    computed = np.concatenate([(starts + w) - starts for _, w, starts in layout])
    rel = np.abs(np.subtract.outer(np.linspace(1.0, fs / 2, 997), nominal)) / nominal
    grid = np.linspace(1.0, fs / 2, 997)[np.all(rel > 1e-6, axis=1)]  # off the widths
    for min_band in np.concatenate([grid, nominal, 1.5 * nominal[:1]]):
        snapped = snap_min_band(float(min_band), fs, 6)
        np.testing.assert_array_equal(computed >= min_band - 1e-9,
                                      computed >= snapped - 1e-9)
        gaps = np.abs(computed - snapped) / computed
        assert snapped > 0.5 * fs or np.min(gaps) > 0.1  # far from every band's width


def test_nearby_speeds_share_one_compiled_diagnosis():
    from jaxbearing.diagnosis._diagnose import _core_jit

    x = np.random.default_rng(3).normal(size=24_007)  # a length no other test uses
    before = _core_jit._cached._cache_size()
    for rpm in (1797.0, 1772.0, 1750.0):
        jb.diagnose(x, 12_000.0, rpm / 60, CWRU)
    assert _core_jit._cached._cache_size() - before == 1
