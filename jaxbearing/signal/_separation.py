r"""Discrete/random separation (DRS, Antoni & Randall 2004): the discrete (periodic)
part of a signal is what a copy of it delayed by $D$ samples still predicts.

With $X_k(f)$ the transforms of Hann-windowed frames of $x$ and $X^D_k(f)$ those of the
same frames $D$ samples earlier,

$$G(f) = \frac{\sum_k X_k(f) X^{D*}_k(f)}{\sum_k |X^D_k(f)|^2} \, e^{-2\pi j f D / f_s}:$$

a line of frequency $f_0$ repeats after any delay, so $G(f_0) \to 1$; a random component
whose correlation has died within $D$ samples gives $G \to 0$ (to within the estimator's
$1/\sqrt{K}$ over $K$ frames). The discrete part is $x$ filtered by $G$ (its impulse
response, Hann-windowed, `frame` taps), the random part what remains. Bearing-fault
impacts ring at kHz carriers and jitter from one impact to the next (slip), so their
carriers do not repeat after $D$: they stay in the random part, while shaft harmonics,
gear mesh and electrical tones go to the discrete part.

??? cite "References"
    J. Antoni, R. B. Randall, "Unsupervised noise cancellation for vibration signals:
    part II - a novel frequency-domain algorithm", MSSP 18 (2004) 103-117.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.signal
import numpy as np

from .._checks import is_concrete


def _check(x, fs, frame, delay):
    if x.ndim != 1:
        raise ValueError(f"signal must be 1-D, got shape {x.shape}")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive number, got {fs!r}")
    if frame < 16 or frame & (frame - 1):
        raise ValueError(f"frame must be a power of two of at least 16 samples, got {frame!r}")
    if delay < frame:
        raise ValueError(f"delay ({delay}) must be at least the frame ({frame} samples): a "
                         "frame and its delayed copy must not share samples, or the random "
                         "part's own samples predict it (white noise would keep the Hann "
                         "window's autocorrelation at the delay as its gain)")
    need = delay + 4 * frame
    if x.shape[0] < need:
        raise ValueError(f"signal has {x.shape[0]} samples; DRS with frame {frame} and "
                         f"delay {delay} needs at least {need} (delay + 4 frames)")
    if is_concrete(x) and not bool(np.all(np.isfinite(np.asarray(x)))):
        raise ValueError("signal contains NaN or inf")


def discrete_random_separation(x, fs: float, frame: int | None = None,
                               delay: int | None = None):
    """`(discrete, random)` parts of `x` (1-D), `discrete + random == x`.

    - `frame`: samples per frame, a power of two (default: the one nearest 0.15 s, 2048
      at 12 kHz); the lines are resolved to `fs / frame` Hz, the filter has `frame` taps,
      and the more frames the record holds the less of the random part leaks through
      (about `1 / sqrt(frames)` of it in amplitude).
    - `delay`: samples (default `frame`; at least `frame`, so that a frame and its
      delayed copy share no sample, and beyond the random part's correlation length:
      for bearing impacts, far beyond their ringing).

    Frames overlap by half. Each sample's discrete part is predicted from the record
    `delay` samples before it and after it (the mean of the two where both exist). See
    the module docstring.
    """
    fs = float(fs)
    frame = int(2 ** round(math.log2(0.15 * fs))) if frame is None else int(frame)
    delay = frame if delay is None else int(delay)
    _check(x, fs, frame, delay)
    return _separate(jnp.asarray(x, dtype=float), fs, frame, delay)


@eqx.filter_jit
def _separate(x, fs, frame, delay):
    n = x.shape[0]
    hop = frame // 2
    count = (n - delay - frame) // hop + 1
    start = jnp.arange(count)[:, None] * hop + jnp.arange(frame)[None, :]
    w = jnp.hanning(frame + 1)[:-1]
    now = jnp.fft.rfft(x[start + delay] * w, axis=-1)
    before = jnp.fft.rfft(x[start] * w, axis=-1)
    # The predictor of x(t) from x(t - delay) (no phase correction by the carriers'
    # frequencies: a line between two carriers keeps its own phase advance), its impulse
    # response centred and Hann-windowed; and by symmetry the predictor from x(t + delay).
    gain = (jnp.sum(now * jnp.conj(before), axis=0)
            / jnp.maximum(jnp.sum(jnp.abs(before) ** 2, axis=0), 1e-300))
    taper = jnp.hanning(frame + 1)[:-1]
    forward = jnp.fft.fftshift(jnp.fft.irfft(gain, frame)) * taper
    backward = jnp.fft.fftshift(jnp.fft.irfft(jnp.conj(gain), frame)) * taper
    # forward: d(t) = sum_j h[j] x(t - delay - (j - frame/2)) = y[t - delay + frame/2]
    lag = delay - frame // 2
    y = jax.scipy.signal.fftconvolve(x, forward, mode="full")
    from_past = jnp.concatenate([jnp.zeros(lag), y[:n - lag]])
    # backward: d(t) = sum_j h[j] x(t + delay - (j - frame/2)) = y[t + delay + frame/2]
    y = jax.scipy.signal.fftconvolve(x, backward, mode="full")
    lead = delay + frame // 2
    from_future = jnp.concatenate([y[lead:], jnp.zeros(lead - frame + 1)])[:n]
    t = jnp.arange(n)
    has_past = t >= lag + frame  # every tap on the record
    has_future = t < n - lead - frame // 2
    both = has_past & has_future
    discrete = jnp.where(both, 0.5 * (from_past + from_future),
                         jnp.where(has_past, from_past, from_future))
    return discrete, x - discrete
