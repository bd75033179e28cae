"""Analytic signal, envelope, (squared) envelope spectrum and spectral peaks."""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Complex, Float

from .._checks import is_concrete, show
from ._filters import band_gain, check_spectrum_args


def analytic_signal(x: Float[Array, "... n"], fs: float = 1.0, band=None, edge_hz=None
                    ) -> Complex[Array, "... n"]:
    """Analytic signal of `x` (mean removed), optionally restricted to `band` = (lo, hi)
    Hz with the edges of `band_gain` (default raised-cosine, 10 % of the band width; 0 for
    a brick wall). Without a band it equals `scipy.signal.hilbert(x - mean)`."""
    check_spectrum_args(x, fs, band)
    return _analytic(jnp.asarray(x), fs, band, edge_hz)


def _analytic(x, fs, band, edge_hz):
    """`analytic_signal` of an array already checked."""
    n = x.shape[-1]
    x = x - jnp.mean(x, axis=-1, keepdims=True)
    spectrum = jnp.fft.fft(x, axis=-1)
    f = np.fft.fftfreq(n, 1.0 / fs)
    h = np.zeros(n)
    h[0] = 1.0
    if n % 2 == 0:
        h[n // 2] = 1.0
        h[1 : n // 2] = 2.0
    else:
        h[1 : (n + 1) // 2] = 2.0
    gain = jnp.asarray(h)
    if band is not None:
        gain = gain * band_gain(f, band[0], band[1], edge_hz)
    return jnp.fft.ifft(spectrum * gain, axis=-1)


def envelope(x, fs: float = 1.0, band=None, edge_hz=None) -> Float[Array, "... n"]:
    """Envelope: magnitude of the analytic signal of `x` in `band` (Hz)."""
    return jnp.abs(analytic_signal(x, fs, band, edge_hz))


def envelope_spectrum(x, fs: float, band=None, *, squared: bool = False, edge_hz=None):
    """One-sided amplitude spectrum of the envelope (or squared envelope, the SES),
    Hann window, mean removed.

    **Returns:** `(freqs, amplitude)`: frequencies in Hz (NumPy) and amplitudes in the
    units of the envelope (or its square), with the same leading axes as `x`.
    """
    check_spectrum_args(x, fs, band, min_length=3)  # a Hann window of 2 is all zeros
    x = jnp.asarray(x)
    env = jnp.abs(_analytic(x, fs, band, edge_hz))  # checked once, above
    env = env**2 if squared else env
    env = env - jnp.mean(env, axis=-1, keepdims=True)
    n = x.shape[-1]
    window = jnp.asarray(np.hanning(n))
    amp = jnp.abs(jnp.fft.rfft(env * window, axis=-1)) * 2.0 / jnp.sum(window)
    return np.fft.rfftfreq(n, 1.0 / fs), amp


def squared_envelope_spectrum(x, fs: float, band=None, edge_hz=None):
    """The squared envelope spectrum (SES) of Randall & Antoni: `envelope_spectrum` of the
    squared envelope."""
    return envelope_spectrum(x, fs, band, squared=True, edge_hz=edge_hz)


def parabolic_shift(below, peak, above):
    """Offset (in bins, within +-0.5) of the vertex of the parabola through the log
    amplitudes of a peak bin and its two neighbours; 0 where they do not form a peak."""
    a_m, a_0, a_p = (jnp.log(v + 1e-300) for v in (below, peak, above))
    denom = a_m - 2 * a_0 + a_p
    shift = jnp.where(denom < 0, 0.5 * (a_m - a_p) / jnp.where(denom < 0, denom, -1.0), 0.0)
    return jnp.clip(shift, -0.5, 0.5)


def _parabolic(freqs, amplitude, k):
    df = freqs[1] - freqs[0]
    k = jnp.clip(k, 1, freqs.shape[0] - 2)
    neighbours = (jnp.take(amplitude, k + d, axis=-1) for d in (-1, 0, 1))
    return freqs[k] + parabolic_shift(*neighbours) * df


def _check_in_spectrum(freqs, lo, hi):
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if freqs.ndim != 1 or freqs.size < 3:
        raise ValueError(f"freqs must be a 1-D grid of at least 3 frequencies, got shape "
                         f"{freqs.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise ValueError(f"band ({show(lo)}, {show(hi)}) Hz must be finite with lo <= hi")
    inside = (freqs[None, :] >= np.atleast_1d(lo)[:, None]) & (
        freqs[None, :] <= np.atleast_1d(hi)[:, None])
    if not np.all(inside.any(axis=-1)):
        raise ValueError(f"no spectral line between {show(lo)} and {show(hi)} Hz: the "
                         f"spectrum covers "
                         f"{freqs[0]:g}-{freqs[-1]:g} Hz in steps of {freqs[1] - freqs[0]:g} Hz")


def peak_in_band(freqs, amplitude, lo, hi) -> tuple[Array, Array]:
    """Frequency (Hz, refined by parabolic interpolation of the log amplitude) and
    amplitude of the largest line between `lo` and `hi` Hz (1-D spectra). An inverted band,
    or one holding no frequency of `freqs`, is a `ValueError` (checked when concrete)."""
    if all(is_concrete(v) for v in (freqs, lo, hi)):
        _check_in_spectrum(np.asarray(freqs), lo, hi)
    freqs = jnp.asarray(freqs)
    mask = (freqs >= lo) & (freqs <= hi)
    k = jnp.argmax(jnp.where(mask, amplitude, -jnp.inf), axis=-1)
    return _parabolic(freqs, amplitude, k), amplitude[k]


def peak_near(freqs, amplitude, target, rel_tol) -> tuple[Array, Array]:
    """Largest line within `rel_tol * target` of `target` Hz: (frequency, amplitude)."""
    return peak_in_band(freqs, amplitude, target * (1 - rel_tol), target * (1 + rel_tol))


def amplitude_at(freqs, amplitude, f0, tol_hz: float) -> Array:
    """Largest spectral amplitude within `tol_hz` of `f0`."""
    freqs = jnp.asarray(freqs)
    mask = jnp.abs(freqs - f0) <= tol_hz
    return jnp.max(jnp.where(mask, amplitude, 0.0), axis=-1)
