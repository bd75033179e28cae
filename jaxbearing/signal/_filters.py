"""Band-pass filtering in the frequency domain (JAX, batchable).

Band-pass filters here are zero-phase FFT masks with raised-cosine edges: exact unit gain
inside the band, no phase distortion, and one FFT for any number of bands. Envelope
analysis needs exactly that. IIR filters run as sequential scans in JAX, which is slow,
and they distort phase unless run forwards and backwards.
"""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._checks import check_band, is_concrete, show


def check_spectrum_args(x, fs, band=None, *, min_length: int = 2):
    """Validate what every spectral function takes: at least `min_length` samples on the
    last axis, a positive finite `fs`, and a band `(lo, hi)` with `0 <= lo < hi <= fs/2`.
    Traced values (inside `jit`) are not checked."""
    if isinstance(x, str | bytes) or (is_concrete(x) and not np.issubdtype(
            np.asarray(x).dtype, np.number)):
        raise TypeError(f"signal must be an array of numbers, got {type(x).__name__}")
    n = np.shape(x)[-1] if np.ndim(x) else 0
    if n < min_length:
        raise ValueError(f"signal has {n} samples on its last axis; need at least "
                         f"{min_length}")
    if is_concrete(fs):
        if isinstance(fs, str | bytes) or np.ndim(fs) != 0:
            raise TypeError(f"sampling rate fs must be a number, got {fs!r}")
        f = float(fs)
        if not (np.isfinite(f) and f > 0):
            raise ValueError(f"sampling rate fs must be a positive number, got {show(fs)}")
    if band is not None:
        try:
            pair = len(band) == 2
        except TypeError:
            pair = False
        if not pair:
            raise ValueError(f"band must be two numbers (lo, hi) in Hz, got {band!r}")
        if all(is_concrete(b) for b in band) and is_concrete(fs):
            check_band("band", band, float(fs))
    if is_concrete(x) and not np.all(np.isfinite(np.asarray(x))):
        raise ValueError("signal contains NaN or inf")


def band_gain(freqs, lo, hi, edge_hz: float | None = None):
    """Gain of the band-pass mask at `freqs` (Hz, may be negative: |f| is used).

    Raised-cosine edges of total width `edge_hz`, centred on `lo` and `hi`: the gain is
    0.5 (-6 dB) at `lo` and `hi`, 1 from `lo + edge_hz / 2` to `hi - edge_hz / 2`, and 0
    beyond `lo - edge_hz / 2` and `hi + edge_hz / 2`. Default (`None`): 10 % of the band
    width, so that an off-bin tone is not smeared by the ringing of a brick wall (which
    reaches 0.83 of the tone in the first and last 50 samples of a record, and wraps an
    impulse near the end to the start). `0`: the brick wall. `lo` and `hi` may be traced.
    """
    f = jnp.abs(jnp.asarray(freqs))
    if edge_hz is None:
        edge_hz = 0.1 * (hi - lo)
    if isinstance(edge_hz, int | float) and edge_hz == 0.0:
        return ((f >= lo) & (f <= hi)).astype(float)

    def ramp(u):  # 0 -> 1 over u in [0, 1]
        u = jnp.clip(u, 0.0, 1.0)
        return 0.5 - 0.5 * jnp.cos(jnp.pi * u)

    return ramp((f - lo) / edge_hz + 0.5) * ramp((hi - f) / edge_hz + 0.5)


def bandpass(x: Float[Array, "... n"], fs: float, lo, hi, edge_hz: float | None = None):
    """Zero-phase band-pass of `x` (sampled at `fs` Hz) to [lo, hi] Hz, edges as in
    `band_gain` (default: raised-cosine, 10 % of the band width)."""
    check_spectrum_args(x, fs, (lo, hi))
    x = jnp.asarray(x)
    n = x.shape[-1]
    f = np.fft.rfftfreq(n, 1.0 / fs)
    spec = jnp.fft.rfft(x, axis=-1) * band_gain(f, lo, hi, edge_hz)
    return jnp.fft.irfft(spec, n, axis=-1)
