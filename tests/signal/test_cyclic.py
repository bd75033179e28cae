"""The cyclic spectral coherence and the improved envelope spectrum against theory and a
direct sum."""

import numpy as np
import pytest

import jaxbearing as jb
from jaxbearing.signal._cyclic import _kernel_ratio


FS, N = 12_000.0, 120_000


def _am_noise(alpha0, m=0.5, seed=0):
    """White noise amplitude-modulated by 1 + m cos(2 pi alpha0 t). Its squared amplitude
    (1 + m^2/2) + 2 m cos + (m^2/2) cos(2 .) makes the coherence, at every carrier,
    m / (1 + m^2/2) at alpha0 and (m^2/4) / (1 + m^2/2) at 2 alpha0, and 0 elsewhere."""
    t = np.arange(N) / FS
    return (1 + m * np.cos(2 * np.pi * alpha0 * t)) * np.random.default_rng(seed).normal(size=N)


def _at(alpha, values, a):
    i = int(np.argmin(np.abs(np.asarray(alpha) - a)))
    return float(np.max(np.asarray(values)[i - 1:i + 2]))


# Carrier shifts 1, 1, 3, 4; 140 Hz lies half a carrier (93.75 Hz) from the nearest
# shift, where the kernel is down to 0.905: without the calibration it would read 0.40.
@pytest.mark.parametrize("alpha0", [107.3, 140.0, 251.0, 400.0])
def test_ies_of_modulated_noise_is_the_theoretical_coherence(alpha0):
    m = 0.5
    coh = jb.spectral_coherence(_am_noise(alpha0, m), FS, 600.0)
    alpha, ies = jb.improved_envelope_spectrum(coh)
    # Measured 0.4437 and 0.4414 at 107.3 and 400 Hz, for 0.4444.
    assert _at(alpha, ies, alpha0) == pytest.approx(m / (1 + m**2 / 2), rel=0.015)
    if 2 * alpha0 < 600.0:
        # 0.0556, plus the bias of |gamma| on noise (its median here is 0.025).
        assert abs(_at(alpha, ies, 2 * alpha0) - m**2 / 4 / (1 + m**2 / 2)) < 0.015
    far = (np.abs(np.asarray(alpha) - alpha0) > 2) & (np.abs(np.asarray(alpha) - 2 * alpha0) > 2)
    far &= np.asarray(alpha) > 2
    assert float(np.max(np.asarray(ies)[far])) < 0.06  # no line anywhere else


def test_coherence_is_one_at_zero_cyclic_frequency_and_the_grid_is_stated():
    coh = jb.spectral_coherence(np.random.default_rng(1).normal(size=N), FS, 300.0)
    assert coh.nw == 128 and coh.hop == 16
    assert np.allclose(np.asarray(coh.coherence)[:, 0], 1.0, atol=1e-12)
    assert coh.alpha_step_hz == pytest.approx(FS / N, rel=1e-9)
    assert float(coh.alpha_hz[-1]) <= 300.0 < float(coh.alpha_hz[-1]) + coh.alpha_step_hz
    assert coh.coherence.shape == (65, coh.alpha_hz.shape[0])


def test_coherence_equals_the_direct_sum_over_frames():
    # The estimator written out for one carrier and three cyclic frequencies (shifts 0,
    # 2 and 5), with numpy loops over frames: the FFT's bin mapping, the shift chosen,
    # the kernel's calibration and the normalisation.
    x = _am_noise(190.0, seed=2)[:24_000]
    coh = jb.spectral_coherence(x, FS, 500.0)
    nw, hop = coh.nw, coh.hop
    w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(nw) / nw)
    frames = (x.size - nw) // hop + 1
    stft = np.array([np.fft.rfft(x[i * hop:i * hop + nw] * w) for i in range(frames)])
    v = np.hanning(frames + 2)[1:-1]
    psd = (v[:, None] * np.abs(stft) ** 2).sum(0) / v.sum()
    k = 20  # 1875 Hz
    dfc = FS / nw
    for a in (40.1, 190.0, 470.2):
        j = int(np.argmin(np.abs(np.asarray(coh.alpha_hz) - a)))
        alpha = float(coh.alpha_hz[j])
        p = int(np.rint(alpha / dfc))
        assert int(coh.shift[j]) == p
        prod = stft[:, k + p] * np.conj(stft[:, k])
        s = np.sum(v * prod * np.exp(-2j * np.pi * alpha * np.arange(frames) * hop / FS))
        s /= v.sum() * _kernel_ratio(alpha - p * dfc, nw, FS)[0]
        s *= np.exp(-1j * np.pi * (alpha - p * dfc) / dfc)  # to the window's centre
        direct = s / np.sqrt(psd[k + p] * psd[k])
        assert complex(coh.coherence[k, j]) == pytest.approx(direct, rel=1e-9, abs=1e-12)


def test_kernel_keeps_most_of_its_height_within_half_a_carrier():
    # Hann^2 = 3/8 - cos/2 + cos(2 .)/8: at half a bin its transform is
    # 3/8 sinc(1/2) + 1/4 (sinc(1/2) + sinc(3/2)) + 1/16 (sinc(3/2) + sinc(5/2)) = 0.3395
    # (large nw), over 3/8.
    nw = 128
    ratio = _kernel_ratio(np.linspace(-0.5, 0.5, 11) * FS / nw, nw, FS)
    sinc = np.sinc
    half = (3 / 8 * sinc(0.5) + (sinc(0.5) + sinc(1.5)) / 4
            + (sinc(1.5) + sinc(2.5)) / 16) / (3 / 8)
    assert ratio.max() == pytest.approx(1.0)
    assert ratio.min() == pytest.approx(half, abs=1e-3)  # 0.9054


def test_phase_of_the_coherence_is_the_modulation_phase():
    # (1 + m cos(2 pi alpha0 t + phi)) n(t): the coherence at alpha0 is
    # m exp(j phi) / (1 + m^2 / 2), at every carrier (time referred to the record's start).
    t = np.arange(N) / FS
    for alpha0, phi in ((140.0, 1.0), (251.0, -2.0)):
        x = (1 + 0.5 * np.cos(2 * np.pi * alpha0 * t + phi)) * np.random.default_rng(4).normal(
            size=N)
        coh = jb.spectral_coherence(x, FS, 300.0)
        j = int(np.argmin(np.abs(np.asarray(coh.alpha_hz) - alpha0)))
        g = np.mean(np.asarray(coh.coherence)[2:-8, j])  # carriers whose partner is inside
        assert abs(g) == pytest.approx(0.5 / 1.125, rel=0.02)
        assert np.angle(g * np.exp(-1j * phi)) == pytest.approx(0.0, abs=0.05)


@pytest.mark.parametrize("kwargs, message", [
    (dict(alpha_max=4000.0), "alpha_max"),
    (dict(alpha_max=300.0, nw=100), "power of two"),
    (dict(alpha_max=300.0, hop=64), "hop"),
])
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        jb.spectral_coherence(np.ones(N), FS, **kwargs)


def test_bad_signal_and_band():
    with pytest.raises(ValueError, match="NaN"):
        jb.spectral_coherence(np.r_[np.nan, np.ones(N)], FS, 300.0)
    coh = jb.spectral_coherence(np.random.default_rng(3).normal(size=N // 4), FS, 300.0)
    with pytest.raises(ValueError, match="lo < hi"):
        jb.improved_envelope_spectrum(coh, (3000.0, 1000.0))
    with pytest.raises(ValueError, match="no pair of carriers"):
        jb.improved_envelope_spectrum(coh, (1000.0, 1100.0))
