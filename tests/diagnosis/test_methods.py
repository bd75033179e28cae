"""The methods beside the default: "band_search" (each family tested in every band of
the tree, its p-value paid for the search, Bonferroni over the bands) and "ies" (the
squared improved envelope spectrum, the cyclic coherence averaged over carriers)."""

import math

import numpy as np
import pytest
from helpers import CWRU

import jaxbearing as jb
from jaxbearing.diagnosis import _diagnose, _methods


FS, FR = 12_000.0, 29.95


def _ringing(n, times, f0, amplitudes, decay=800.0):
    x = np.zeros(n)
    for t0, a in zip(times, amplitudes):
        i = int(t0 * FS)
        m = min(n - i, 400)
        tt = np.arange(m) / FS
        x[i:i + m] += a * np.exp(-decay * tt) * np.sin(2 * np.pi * f0 * tt)
    return x


def _hidden_fault(seed=1, duration=2.0):
    """Outer-race impacts (BPFO with 1 % random slip, cumulative) ringing at 4.7 kHz, and
    12 strong impacts at random times ringing at 1.3 kHz, in unit white noise. The random
    impacts are the most impulsive thing in the record, so the kurtogram picks their band,
    where no line is periodic."""
    rng = np.random.default_rng(seed)
    n = int(FS * duration)
    bpfo = float(CWRU.bpfo_order) * FR
    times = np.cumsum(1 / bpfo * (1 + 0.01 * rng.standard_normal(400)))
    times = times[times < duration - 0.04]
    periodic = _ringing(n, times, 4700.0, np.full(times.size, 1.5))
    k = 12
    random = _ringing(n, np.sort(rng.uniform(0, duration - 0.04, k)), 1300.0,
                      rng.choice([-1.0, 1.0], k) * 8.0)
    return periodic + random + rng.normal(size=n)


def test_band_search_finds_a_fault_the_kurtogram_band_misses():
    x = _hidden_fault()
    kurt = jb.diagnose(x, FS, FR, CWRU)
    assert kurt.band_hz[1] <= 2000.0  # the random impacts' band
    assert kurt.fault == "normal"
    found = jb.diagnose(x, FS, FR, CWRU, jb.DiagnosisSettings(methods=("band_search",)))
    assert found.fault == "outer_race"
    assert found.p_values["outer_race"] < 1e-10
    lo, hi = found.band_hz
    assert lo <= 4700.0 <= hi  # the band of the periodic impacts' ringing
    assert found.evidence["outer_race"]["band_hz"] == [lo, hi]
    assert found.method == "band_search"
    assert abs(found.line_deviation_percent) < 1.0


def test_band_search_p_value_is_the_smallest_band_p_value_times_the_bands():
    x = _hidden_fault(seed=3, duration=1.0)
    settings = jb.DiagnosisSettings(methods=("band_search",))
    res = jb.diagnose(x, FS, FR, CWRU, settings)
    # The per-band p-values, by the same pieces the method uses.
    orders, windows, min_band, n_shaft = _diagnose._window_bins(FS, x.size, [FR], CWRU,
                                                                settings)
    xw, _, _ = _diagnose._band_and_whiten(x, FS, settings, min_band)
    per_band, bands = _methods.band_search_all(xw, FS, FS / x.size, FR, orders, windows,
                                                settings, min_band, n_shaft)
    assert bands.shape[0] == _methods.search_bands(FS, min_band, settings).shape[0] >= 5
    for fam in _methods.FAMILIES:
        log_p = np.asarray(per_band[fam]["log_p"])
        expected = min(1.0, bands.shape[0] * math.exp(log_p.min()))
        assert res.p_values[fam] == pytest.approx(expected, rel=1e-6), fam
        assert res.evidence[fam]["band_hz"] == [float(v) for v in bands[np.argmin(log_p)]]


def test_band_search_false_alarm_rate_on_noise_stays_below_alpha():
    # Bonferroni over the bands is conservative: on white noise the record-level alarm
    # rate (any family below alpha / 3) is at most alpha (5 of 60 measured at alpha = 0.1).
    # Without the factor for the 7 bands searched it is several times alpha (22 of 60).
    rng = np.random.default_rng(11)
    xs = rng.normal(size=(60, 6000))  # 0.5 s
    settings = jb.DiagnosisSettings(methods=("band_search",), alpha=0.1, null_draws=500)
    res = jb.diagnose_batch(xs, FS, FR, CWRU, settings)
    alarms = sum(min(r.p_values.values()) < 0.1 / 3 for r in res)
    assert alarms <= 9  # 60 x 0.1 = 6 expected at most (Bonferroni: fewer)
    bands = _methods.search_bands(FS, _diagnose._window_bins(FS, 6000, [FR], CWRU,
                                                             settings)[2], settings)
    assert bands.shape[0] == 7
    unadjusted = sum(min(r.p_values.values()) / bands.shape[0] < 0.1 / 3 for r in res)
    assert unadjusted > 12  # the factor matters: without it, above 2x alpha


def test_band_search_level_is_checked():
    with pytest.raises(ValueError, match="band_search_level"):
        jb.DiagnosisSettings(band_search_level=7)


def test_ies_finds_the_fault_the_kurtogram_band_misses():
    # Each carrier counts by the share of its power that is modulated: the periodic
    # impacts' carriers near 4.7 kHz are modulated at BPFO, the random impacts' are not.
    found = jb.diagnose(_hidden_fault(), FS, FR, CWRU, jb.DiagnosisSettings(methods=("ies",)))
    assert found.fault == "outer_race" and found.method == "ies"
    assert found.p_values["outer_race"] < 1e-5  # 5.9e-7 measured
    assert min(found.p_values["inner_race"], found.p_values["ball"]) > 0.01
    assert abs(found.line_deviation_percent) < 1.0


def _aperiodic_impacts(count=100, seed=5):
    """1 s of unit white noise with 6 strong impacts at random times ringing at 1.3 kHz:
    they ring in several carriers at once, which then share one cyclic spectrum."""
    rng = np.random.default_rng(seed)
    xs = []
    for _ in range(count):
        times = np.sort(rng.uniform(0, 0.96, 6))
        xs.append(rng.normal(size=12_000)
                  + _ringing(12_000, times, 1300.0, rng.choice([-1.0, 1.0], 6) * 8.0))
    return np.stack(xs)


def test_ies_false_alarm_rate_on_noise_and_aperiodic_impacts(monkeypatch):
    # The null is the mean of as many independent noise spectra as the record's spread
    # allows. Record-level alarms at alpha = 0.3 of the comb's own p-value (measured):
    # Gaussian noise 0.13, aperiodic impacts 0.08 (conservative; the kurtogram method:
    # 0.09); with the null of every carrier regardless of the spread, the impacts alarm
    # far more often (0.41). The decision's p-value (the intersection-union test) is
    # more conservative still, and stays within alpha either way.
    def rates(xs, draws=500):  # another draws count: another compilation
        settings = jb.DiagnosisSettings(methods=("ies",), null_draws=draws, alpha=0.3)
        res = jb.diagnose_batch(xs, FS, FR, CWRU, settings)
        comb = np.mean([min(r.evidence[f]["p_value_comb"] for f in r.p_values) < 0.1
                        for r in res])
        return comb, np.mean([min(r.p_values.values()) < 0.1 for r in res])

    noise = np.random.default_rng(6).normal(size=(100, 12_000))
    impacts = _aperiodic_impacts()
    for xs in (noise, impacts):
        comb, decision = rates(xs)
        assert comb <= 0.3 and decision <= comb
    monkeypatch.setattr(_methods, "_ies_dof_index", lambda power, counts: len(counts) - 1)
    assert rates(impacts, draws=501)[0] > 0.3
