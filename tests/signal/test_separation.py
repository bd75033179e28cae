"""Discrete/random separation: lines to the discrete part, noise and jittered impacts to
the random part."""

import numpy as np
import pytest

import jaxbearing as jb


FS, N = 12_000.0, 120_000


def _lines(t):
    # 347.3 and 1210.7 Hz fall between the 5.86 Hz carriers of the default frame (2048).
    return (np.sin(2 * np.pi * 60.1 * t + 0.3) + 0.5 * np.sin(2 * np.pi * 347.3 * t + 1.0)
            + 0.3 * np.sin(2 * np.pi * 1210.7 * t + 2.0))


def test_lines_go_to_the_discrete_part_and_noise_to_the_random_part():
    t = np.arange(N) / FS
    lines, noise = _lines(t), np.random.default_rng(0).normal(size=N)
    discrete, random = jb.discrete_random_separation(lines + noise, FS)
    discrete, random = np.asarray(discrete), np.asarray(random)
    assert np.allclose(discrete + random, lines + noise, atol=1e-12)
    # Measured: 0.104 relative error (the noise the gain lets through, about
    # 1 / sqrt(frames)), the random part's variance 0.993 for 1.
    assert np.linalg.norm(discrete - lines) / np.linalg.norm(lines) < 0.15
    assert np.var(random) == pytest.approx(1.0, abs=0.03)
    assert np.corrcoef(random, noise)[0, 1] > 0.99


def test_jittered_impacts_stay_in_the_random_part():
    # Impacts at BPFO with 1 % cumulative random slip, ringing at 3.5 kHz: their carriers
    # do not repeat after the delay. Measured: 0.4 % of their energy in the discrete part.
    rng = np.random.default_rng(1)
    times = np.cumsum(1 / 107.3 * (1 + 0.01 * rng.standard_normal(2000)))
    x = np.zeros(N)
    tt = np.arange(400) / FS
    for t0 in times[times < N / FS - 0.04]:
        i = int(t0 * FS)
        x[i:i + 400] += np.exp(-800 * tt) * np.sin(2 * np.pi * 3500 * tt)
    discrete, _ = jb.discrete_random_separation(x + 0.1 * rng.normal(size=N), FS)
    assert np.sum(np.asarray(discrete) ** 2) / np.sum(x**2) < 0.02


def test_bad_arguments():
    x = np.random.default_rng(2).normal(size=N)
    with pytest.raises(ValueError, match="must not share samples"):
        jb.discrete_random_separation(x, FS, frame=2048, delay=1000)
    with pytest.raises(ValueError, match="power of two"):
        jb.discrete_random_separation(x, FS, frame=1000)
    with pytest.raises(ValueError, match="needs at least"):
        jb.discrete_random_separation(x[:5000], FS)
    with pytest.raises(ValueError, match="NaN"):
        jb.discrete_random_separation(np.r_[np.nan, x], FS)


def test_diagnosis_with_drs_analyses_the_random_part():
    # Outer-race impacts (1 % slip, ringing at 3.5 kHz) under tones 30x their RMS, three
    # of them inside the ringing's band. The verdict alone would not show DRS at work
    # (the pre-whitening, or the kurtogram's band, removes these tones as well: outer
    # race without DRS too); what is DRS's is that the pipeline analyses its random
    # part, and that this part is the impacts.
    from helpers import CWRU

    from jaxbearing.diagnosis import _diagnose

    rng = np.random.default_rng(4)
    bpfo = float(CWRU.bpfo_order) * 29.95
    times = np.cumsum(1 / bpfo * (1 + 0.01 * rng.standard_normal(2000)))
    x = np.zeros(N // 4)  # 2.5 s
    tt = np.arange(400) / FS
    for t0 in times[times < x.size / FS - 0.04]:
        i = int(t0 * FS)
        x[i:i + 400] += np.exp(-800 * tt) * np.sin(2 * np.pi * 3500 * tt)
    impacts = x + 0.2 * np.std(x) * rng.normal(size=x.size)
    t = np.arange(x.size) / FS
    tones = 30 * np.std(impacts) * (_lines(t) + np.sin(2 * np.pi * 3412.3 * t)
                                    + np.sin(2 * np.pi * 3601.7 * t))
    settings = jb.DiagnosisSettings(drs=True)
    res = jb.diagnose(impacts + tones, FS, 29.95, CWRU, settings)
    assert res.fault == "outer_race" and res.p_values["outer_race"] < 1e-6
    # The pipeline's signal is the pre-whitened random part.
    y = impacts + tones
    y = y - y.mean()
    whitened, _, _ = _diagnose._band_and_whiten(y, FS, settings, 1000.0)
    expected = jb.prewhiten(jb.discrete_random_separation(y, FS)[1])
    assert np.allclose(np.asarray(whitened), np.asarray(expected), atol=1e-9)
    # And the random part is the impacts: correlation 0.952 measured, 0.044 before.
    random = np.asarray(jb.discrete_random_separation(y, FS)[1])
    assert np.corrcoef(random, impacts)[0, 1] > 0.9 > 0.1 > np.corrcoef(y, impacts)[0, 1]
