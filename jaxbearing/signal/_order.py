"""Order tracking: resample a signal to uniform shaft angle (computed order tracking)."""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def angular_resample(
    x: Float[Array, " n"], angle: Float[Array, " n"], samples_per_rev: int, *,
    antialias: bool = True,
) -> tuple[Array, Array]:
    """Resample `x`, given at shaft angles `angle` (rad, increasing), onto a uniform angle
    grid of `samples_per_rev` samples per revolution (linear interpolation).

    With `antialias` (default), `x` is first low-passed (zero phase, raised-cosine edge
    from 0.8 to 1.0 times the cut-off) at the Nyquist frequency of the new grid where the
    shaft turns slowest, `samples_per_rev / 2` times the lowest speed: without it, what
    lies above folds into the orders (a 2 kHz tone put 77 % of its power into orders 0-32
    at 64 samples per revolution). Where the new grid is finer everywhere, nothing is
    filtered. Samples whose angle is NaN (outside a tacho's pulses, `angle_from_tacho`) at
    the ends are dropped; NaN inside is an error.

    **Returns:** `(angles, values)` on the uniform grid. The order spectrum of `values`
    has its lines at orders (multiples of shaft speed) whatever the speed profile. The grid
    length depends on the total angle, so `angle` must be concrete.
    """
    angle = np.asarray(angle, dtype=float)
    x = jnp.asarray(x)
    if angle.shape != x.shape[-1:]:
        raise ValueError(f"angle has shape {angle.shape}, the signal {x.shape}")
    finite = np.isfinite(angle)
    if not finite.any():
        raise ValueError("shaft angle is NaN everywhere")
    first, last = np.argmax(finite), len(angle) - np.argmax(finite[::-1])
    if not finite[first:last].all():
        raise ValueError("shaft angle has NaN inside the record")
    angle, x = angle[first:last], x[..., first:last]
    if angle.size < 4 or np.any(np.diff(angle) <= 0):
        raise ValueError("shaft angle must be strictly increasing (speed > 0 throughout)")
    if antialias:
        # Cut-off in cycles per input sample: half the new rate where it is lowest.
        cut = 0.5 * samples_per_rev * float(np.min(np.diff(angle))) / (2 * np.pi)
        if cut < 0.5:
            n = x.shape[-1]
            f = np.fft.rfftfreq(n)
            u = np.clip((f - 0.8 * cut) / (0.2 * cut), 0.0, 1.0)
            gain = 0.5 + 0.5 * np.cos(np.pi * u)
            x = jnp.fft.irfft(jnp.fft.rfft(x, axis=-1) * jnp.asarray(gain), n, axis=-1)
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
    the angle is interpolated between edges with a cubic (monotone) spline. Before the
    first edge and after the last the angle is not known: it is NaN there, not
    extrapolated (`angular_resample` drops those ends)."""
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
    return PchipInterpolator(t_edges, angle_edges, extrapolate=False)(t)


def order_spectrum(values, samples_per_rev: int, pad: int = 1):
    """Amplitude spectrum of an angle-domain signal: `(orders, amplitude)`, Hann window."""
    values = jnp.asarray(values) - jnp.mean(values)
    n = values.shape[-1]
    window = jnp.asarray(np.hanning(n))
    amp = jnp.abs(jnp.fft.rfft(values * window, pad * n)) * 2.0 / jnp.sum(window)
    return np.fft.rfftfreq(pad * n, 1.0 / samples_per_rev), amp
