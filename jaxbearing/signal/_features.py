"""Time-domain condition indicators (standardised moments, no square roots around
kurtosis or skewness: `method.md` erratum 4)."""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._checks import is_concrete


def _check(x, *, moments: bool = False):
    """At least two finite samples; for the standardised moments, not constant (checked
    where concrete; inside `jit` NaN in gives NaN out, and a constant record gives NaN)."""
    if isinstance(x, str | bytes):
        raise TypeError(f"signal must be an array of numbers, got {type(x).__name__}")
    n = np.shape(x)[-1] if np.ndim(x) else 0
    if n < 2:
        raise ValueError(f"a time feature needs at least 2 samples, got {n}")
    if is_concrete(x):
        arr = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError("signal contains NaN or inf")
        flat = np.ptp(arr, axis=-1) == 0
        if moments and np.any(flat):
            where = ("" if arr.ndim == 1 else
                     f" (batch rows {np.argwhere(flat).tolist()[:5]}; drop them)")
            raise ValueError(f"signal is constant{where}: its kurtosis and skewness are "
                             "undefined")
    return jnp.asarray(x)


def rms(x: Float[Array, "... n"]) -> Float[Array, "..."]:
    """Root mean square $\\sqrt{\\overline{x^2}}$."""
    x = _check(x)
    return jnp.sqrt(jnp.mean(x**2, axis=-1))


def _central(x, k):
    return jnp.mean((x - jnp.mean(x, axis=-1, keepdims=True)) ** k, axis=-1)


def kurtosis(x) -> Float[Array, "..."]:
    """Pearson kurtosis $m_4 / m_2^2$ (3 for a Gaussian)."""
    x = _check(x, moments=True)
    return _central(x, 4) / _central(x, 2) ** 2


def skewness(x) -> Float[Array, "..."]:
    """Skewness $m_3 / m_2^{3/2}$."""
    x = _check(x, moments=True)
    return _central(x, 3) / _central(x, 2) ** 1.5


def crest_factor(x) -> Float[Array, "..."]:
    """$\\max|x| / \\mathrm{RMS}$."""
    x = _check(x)
    return jnp.max(jnp.abs(x), axis=-1) / rms(x)


def peak_to_peak(x) -> Float[Array, "..."]:
    """$\\max x - \\min x$."""
    x = _check(x)
    return jnp.max(x, axis=-1) - jnp.min(x, axis=-1)


def time_features(x) -> dict[str, Array]:
    """All of the above, by name."""
    return {"rms": rms(x), "kurtosis": kurtosis(x), "skewness": skewness(x),
            "crest_factor": crest_factor(x), "peak_to_peak": peak_to_peak(x)}
