"""Signal processing against SciPy/NumPy references and analytic signals."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal
import scipy.stats

import jaxbearing as jb


FS = 12_000.0


def _t(n=12_000):
    return np.arange(n) / FS


def test_analytic_signal_equals_scipy_hilbert():
    rng = np.random.default_rng(0)
    for n in (1000, 1001):
        x = rng.normal(size=n)
        ours = np.asarray(jb.analytic_signal(jnp.asarray(x)))
        ref = scipy.signal.hilbert(x - x.mean())
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)


def test_envelope_of_am_signal_is_its_modulation():
    t = _t()
    modulation = 1.0 + 0.5 * np.cos(2 * np.pi * 30 * t)
    x = modulation * np.cos(2 * np.pi * 3000 * t)
    env = np.asarray(jb.envelope(jnp.asarray(x), FS, (2000.0, 4000.0)))
    # Away from the ends (periodic extension is exact here: whole periods).
    np.testing.assert_allclose(env, modulation, atol=1e-9)
    f, a = jb.envelope_spectrum(jnp.asarray(x), FS, (2000.0, 4000.0))
    peak_f, peak_a = jb.peak_in_band(f, a, 5, 500)
    assert float(peak_f) == pytest.approx(30.0, abs=1e-6)
    # Hann-windowed line of amplitude 0.5, 30 Hz on a bin: amplitude 0.5 exactly.
    assert float(peak_a) == pytest.approx(0.5, rel=1e-6)
    # Squared envelope of (1 + m cos)^2 has a line at 30 Hz of amplitude 2 m = 1.0.
    f2, a2 = jb.squared_envelope_spectrum(jnp.asarray(x), FS, (2000.0, 4000.0))
    assert float(jb.amplitude_at(f2, a2, 30.0, 0.5)) == pytest.approx(1.0, rel=1e-6)
    assert float(jb.amplitude_at(f2, a2, 60.0, 0.5)) == pytest.approx(0.125, rel=1e-6)


def test_bandpass_passes_in_band_tones_and_rejects_others():
    t = _t()
    inside = np.sin(2 * np.pi * 3000 * t)
    outside = np.sin(2 * np.pi * 1000 * t) + np.sin(2 * np.pi * 5000 * t)
    y = np.asarray(jb.bandpass(jnp.asarray(inside + outside), FS, 2500.0, 3500.0))
    np.testing.assert_allclose(y, inside, atol=1e-10)
    # Raised-cosine edges: gain 1/2 at the nominal edge, 1 inside, 0 beyond.
    g = np.asarray(jb.band_gain(np.array([2000.0, 2450.0, 2500.0, 2550.0, 3000.0]),
                                2500.0, 3500.0, edge_hz=100.0))
    np.testing.assert_allclose(g, [0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-12)


def test_decimate_keeps_band_and_removes_aliases():
    fs_in, q = 48_000.0, 4
    t = np.arange(48_000) / fs_in
    keep = np.sin(2 * np.pi * 1000 * t)
    alias = np.sin(2 * np.pi * 10_000 * t)  # would fold to 2 kHz at 12 kHz
    y = np.asarray(jb.decimate(jnp.asarray(keep + alias), q))
    ref = keep[::q]
    core = slice(200, -200)
    assert np.max(np.abs(y[core] - ref[core])) < 1e-3


def test_time_features_match_scipy():
    x = np.random.default_rng(1).gamma(2.0, size=5000)
    f = {k: float(v) for k, v in jb.time_features(jnp.asarray(x)).items()}
    assert f["kurtosis"] == pytest.approx(scipy.stats.kurtosis(x, fisher=False), rel=1e-12)
    assert f["skewness"] == pytest.approx(scipy.stats.skew(x), rel=1e-12)
    assert f["rms"] == pytest.approx(np.sqrt(np.mean(x**2)), rel=1e-12)
    assert f["crest_factor"] == pytest.approx(np.max(np.abs(x)) / np.sqrt(np.mean(x**2)))
    assert f["peak_to_peak"] == pytest.approx(np.ptp(x))
    # Batched over rows.
    xs = np.stack([x, 2 * x])
    np.testing.assert_allclose(np.asarray(jb.kurtosis(jnp.asarray(xs))), f["kurtosis"])


def _impulse_train(n, fs, rate_hz, carrier_hz, decay_s, rng):
    t = np.arange(n) / fs
    x = np.zeros(n)
    tau = np.arange(int(8 * decay_s * fs)) / fs
    ring = np.exp(-tau / decay_s) * np.sin(2 * np.pi * carrier_hz * tau)
    for t0 in np.arange(0.01, t[-1] - 0.01, 1 / rate_hz):
        k = int(t0 * fs)
        x[k:k + ring.size] += ring[: n - k]
    return x


def test_kurtogram_finds_the_band_of_an_impulse_train_in_noise():
    rng = np.random.default_rng(2)
    n = 2**15
    x = _impulse_train(n, FS, 97.0, 4200.0, 3e-4, rng)
    x = x / np.std(x) + 2.5 * rng.normal(size=n)  # buried: kurtosis 3.8
    assert float(jb.kurtosis(jnp.asarray(x))) < 4.0
    kg = jb.kurtogram(jnp.asarray(x), FS, max_level=5)
    lo, hi = float(kg.best_lo), float(kg.best_hi)
    assert lo <= 4200.0 <= hi
    assert hi - lo <= FS / 4  # a sub-band (level >= 1), not the whole spectrum
    # Gaussian noise alone: SK near 0 in every band; the impulses' band stands out.
    kn = jb.kurtogram(jnp.asarray(rng.normal(size=n)), FS, max_level=5)
    assert float(jnp.max(kn.sk)) < 0.4
    assert float(kg.best_sk) > max(0.7, 2.5 * float(jnp.max(kn.sk)))
    # The envelope in that band shows the impulse rate.
    f, a = jb.squared_envelope_spectrum(jnp.asarray(x), FS, (lo, hi))
    assert float(jb.peak_in_band(f, a, 20, 400)[0]) == pytest.approx(97.0, rel=5e-3)


def test_prewhitening_flattens_the_spectrum_and_reveals_impulses():
    rng = np.random.default_rng(3)
    n = 2**14
    t = np.arange(n) / FS
    tones = 20 * np.sin(2 * np.pi * 60 * t) + 10 * np.sin(2 * np.pi * 180 * t)
    impulses = _impulse_train(n, FS, 107.0, 3500.0, 2e-4, rng)
    x = tones + impulses + 0.05 * rng.normal(size=n)
    y = np.asarray(jb.prewhiten(jnp.asarray(x)))
    mag = np.abs(np.fft.rfft(y))[1:-1]
    np.testing.assert_allclose(mag, mag[0], rtol=1e-9)  # |Y| flat: unit magnitude
    assert float(jb.kurtosis(jnp.asarray(y))) > float(jb.kurtosis(jnp.asarray(x))) + 1.0
    # Reference: the definition, in NumPy.
    X = np.fft.fft(x - x.mean())
    X[0] = 0.0  # the mean is removed first: no DC to whiten
    np.testing.assert_allclose(y, np.real(np.fft.ifft(X / np.maximum(np.abs(X), 1e-300))),
                               atol=1e-12)


def test_order_tracking_of_impulses_under_a_speed_chirp_gives_one_order_line():
    fs = 20_000.0
    n = 200_000
    t = np.arange(n) / fs
    speed = 10.0 + 2.0 * t  # 10 -> 30 Hz
    angle = jb.angle_from_speed(t, speed)
    order = 3.5
    # An impulsive train, one smooth pulse every 2 pi / order of shaft angle (band-limited
    # to order ~30, so 64 samples per revolution resolve it).
    x = np.exp(4.0 * np.cos(order * angle))
    _, xa = jb.angular_resample(jnp.asarray(x), angle, samples_per_rev=64)
    orders, amp = jb.order_spectrum(xa, 64, pad=4)
    amp = np.asarray(amp)
    sel = (orders > 1) & (orders < 6)
    assert orders[sel][np.argmax(amp[sel])] == pytest.approx(order, rel=5e-3)
    # In the time domain the impulse rate sweeps 35 -> 105 Hz: no single line.
    f = np.fft.rfftfreq(n, 1 / fs)
    hann = np.hanning(n)
    spec = np.abs(np.fft.rfft((x - x.mean()) * hann)) * 2 / hann.sum()
    band = (f > 30) & (f < 110)
    line = amp[sel].max()
    assert spec[band].max() < 0.1 * line
    # Tacho with 1 pulse per revolution gives the same angle (to the edge timing).
    tacho = (np.mod(angle, 2 * np.pi) < np.pi).astype(float)
    angle_t = jb.angle_from_tacho(t, tacho, 1)
    inner = slice(20_000, 180_000)
    offset = np.mean(angle_t[inner] - angle[inner])
    assert np.max(np.abs(angle_t[inner] - angle[inner] - offset)) < 0.05


def test_envelope_functions_are_jittable_and_batch():
    x = jnp.asarray(np.random.default_rng(4).normal(size=(3, 4096)))
    f, a = jax.jit(lambda v: jb.squared_envelope_spectrum(v, FS, (1000.0, 3000.0))[1])(x), None
    assert f.shape == (3, 2049)
    single = jb.squared_envelope_spectrum(x[1], FS, (1000.0, 3000.0))[1]
    np.testing.assert_allclose(np.asarray(f[1]), np.asarray(single), atol=1e-14)
    del a


def test_med_sharpens_impacts_and_is_a_fixed_point_of_wiggins_iteration():
    from scipy.stats import kurtosis

    rng = np.random.default_rng(0)
    n = 24_000
    spikes = np.zeros(n)
    spikes[::111] = 1.0
    t = np.arange(300) / FS
    ring = np.exp(-t * 600) * np.sin(2 * np.pi * 3000 * t)
    x = np.convolve(spikes, ring)[:n] + rng.normal(size=n) * 0.3
    f, y = jb.med_filter(x, taps=64, iterations=100)
    f, y = np.asarray(f), np.asarray(y)
    assert np.linalg.norm(f) == pytest.approx(1.0, rel=1e-12)
    # The output is the filter applied to x (mean removed), as NumPy convolves it.
    np.testing.assert_allclose(y, np.convolve(x - x.mean(), f)[:n], atol=1e-9 * np.abs(y).max())
    assert kurtosis(y) > 3 * kurtosis(x)
    # Wiggins' fixed point: f is proportional to R^-1 b(f).
    xc = x - x.mean()
    r = np.array([xc[d:] @ xc[:n - d] for d in range(64)])
    big_r = r[np.abs(np.arange(64)[:, None] - np.arange(64)[None, :])]
    b = np.array([(y[d:] ** 3) @ xc[:n - d] for d in range(64)])
    g = np.linalg.solve(big_r, b)
    g /= np.linalg.norm(g)
    assert np.max(np.abs(g - f)) < 1e-3
    with pytest.raises(ValueError, match="samples"):
        jb.med_filter(x[:100], taps=64)
