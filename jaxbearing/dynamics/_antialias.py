"""Anti-alias low-pass and decimation: how `simulate` turns its fine integration grid into
samples at the sensor's rate (the signal stage re-exports `decimate` for users)."""

import jax.numpy as jnp
import numpy as np
import scipy.signal
from jax.scipy.signal import fftconvolve
from jaxtyping import Array, Float


def lowpass_taps(factor: int, taps_per_factor: int = 40) -> np.ndarray:
    """Kaiser-window FIR taps for decimation by `factor`. Measured response, in fractions
    of the output rate: flat within 0.07 dB below 0.40, -6 dB at 0.45, -30 dB at 0.49,
    below -63 dB from 0.51 and below -84 dB from 0.55 (so what folds into the band below
    0.45 from above Nyquist is attenuated by at least 63 dB)."""
    numtaps = taps_per_factor * factor + 1
    return scipy.signal.firwin(numtaps, 0.9 / factor, window=("kaiser", 8.0))


def decimate(x: Float[Array, "... n"], factor: int) -> Float[Array, "... m"]:
    """Low-pass filter (zero phase, `lowpass_taps`) and keep every `factor`-th sample."""
    if factor == 1:
        return x
    taps = jnp.asarray(lowpass_taps(factor), dtype=x.dtype)
    if x.ndim == 1:
        return fftconvolve(x, taps, mode="same")[::factor]
    flat = x.reshape(-1, x.shape[-1])
    out = jnp.stack([fftconvolve(row, taps, mode="same") for row in flat])
    return out.reshape(*x.shape[:-1], -1)[..., ::factor]
