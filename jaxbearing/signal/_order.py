"""Order tracking: resample a signal to uniform shaft angle (computed order tracking)."""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def angular_resample(
    x: Float[Array, " n"], angle: Float[Array, " n"], samples_per_rev: int
) -> tuple[Array, Array]:
    """Resample `x`, given at shaft angles `angle` (rad, increasing), onto a uniform angle
    grid of `samples_per_rev` samples per revolution (linear interpolation).

    **Returns:** `(angles, values)` on the uniform grid. The order spectrum of `values`
    has its lines at orders (multiples of shaft speed) whatever the speed profile. The grid
    length depends on the total angle, so `angle` must be concrete.
    """
    angle = np.asarray(angle)
    if np.any(np.diff(angle) <= 0):
        raise ValueError("shaft angle must be strictly increasing (speed > 0 throughout)")
    n_rev = (angle[-1] - angle[0]) / (2 * np.pi)
    m = int(np.floor(n_rev * samples_per_rev))
    grid = angle[0] + np.arange(m) * (2 * np.pi / samples_per_rev)
    return jnp.asarray(grid), jnp.interp(jnp.asarray(grid), jnp.asarray(angle), x)


def angle_from_speed(t, speed_hz) -> np.ndarray:
    """Shaft angle (rad) at times `t` from a sampled speed (Hz), trapezoidal integral."""
    t, speed_hz = np.asarray(t, float), np.asarray(speed_hz, float)
    if t.shape != speed_hz.shape:
        raise ValueError(f"t and speed_hz differ in shape: {t.shape} vs {speed_hz.shape}")
    steps = 0.5 * (speed_hz[1:] + speed_hz[:-1]) * np.diff(t)
    return 2 * np.pi * np.concatenate([[0.0], np.cumsum(steps)])


def angle_from_tacho(t, tacho, pulses_per_rev: int = 1, threshold=None) -> np.ndarray:
    """Shaft angle (rad) at times `t` from a tacho or encoder signal: rising edges through
    `threshold` (default: midway between min and max) are `2 pi / pulses_per_rev` apart;
    the angle is interpolated between edges with a cubic (monotone) spline."""
    from scipy.interpolate import PchipInterpolator

    t, tacho = np.asarray(t, float), np.asarray(tacho, float)
    threshold = 0.5 * (tacho.min() + tacho.max()) if threshold is None else threshold
    above = tacho >= threshold
    idx = np.nonzero(~above[:-1] & above[1:])[0]
    if idx.size < 3:
        raise ValueError(f"tacho signal has {idx.size} rising edges; need at least 3")
    # Sub-sample edge times by linear interpolation across the threshold.
    frac = (threshold - tacho[idx]) / (tacho[idx + 1] - tacho[idx])
    t_edges = t[idx] + frac * (t[idx + 1] - t[idx])
    angle_edges = 2 * np.pi * np.arange(idx.size) / pulses_per_rev
    return PchipInterpolator(t_edges, angle_edges, extrapolate=True)(t)


def order_spectrum(values, samples_per_rev: int, pad: int = 1):
    """Amplitude spectrum of an angle-domain signal: `(orders, amplitude)`, Hann window."""
    values = jnp.asarray(values) - jnp.mean(values)
    n = values.shape[-1]
    window = jnp.asarray(np.hanning(n))
    amp = jnp.abs(jnp.fft.rfft(values * window, pad * n)) * 2.0 / jnp.sum(window)
    return np.fft.rfftfreq(pad * n, 1.0 / samples_per_rev), amp
