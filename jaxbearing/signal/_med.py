r"""Minimum entropy deconvolution (Wiggins 1978; for bearings, Sawalhi, Randall & Endo 2007).

An FIR filter $f$ of $L$ taps that maximises the kurtosis of its output $y = f * x$:
impacts smeared by the transfer path are sharpened back into impulses. Setting the
gradient of $\sum y^4 / (\sum y^2)^2$ to zero gives the fixed point

$$R f = \frac{\sum_k y_k^2}{\sum_k y_k^4} \, b, \qquad
R_{lm} = \sum_k x_{k-l} x_{k-m}, \quad b_l = \sum_k y_k^3 x_{k-l},$$

iterated from a delay filter (one tap at the centre), $f$ normalised each step. $R$ is the
Toeplitz autocorrelation matrix of $x$ and $b$ a cross-correlation, both by FFT; the
iteration is a fixed number of steps in `lax.fori_loop`, so the whole is jittable.
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


def _xcorr(a, b, taps):
    """c_l = sum_k a_k b_{k-l} for l = 0..taps-1 (circular, zero-padded: linear)."""
    n = a.shape[-1]
    m = 1 << (n + taps).bit_length()
    fa, fb = jnp.fft.rfft(a, m), jnp.fft.rfft(b, m)
    return jnp.fft.irfft(fa * jnp.conj(fb), m)[:taps]


def _filter(x, f):
    """y_k = sum_l f_l x_{k-l}, the output aligned with x (first len(x) samples)."""
    n, taps = x.shape[-1], f.shape[-1]
    m = 1 << (n + taps).bit_length()
    return jnp.fft.irfft(jnp.fft.rfft(x, m) * jnp.fft.rfft(f, m), m)[:n]


def med_filter(x: Float[Array, " n"], taps: int = 64, iterations: int = 30
               ) -> tuple[Array, Array]:
    """The MED filter of `x` and its output: `(f, y)`, `f` of `taps` taps (unit norm),
    `y = f * x` (same length as `x`). The iteration is not guaranteed to converge in
    `iterations` steps (on noise it does not settle in 30); a test checks that on impacts
    through a resonance it raises the kurtosis threefold and reaches the fixed point.
    Taper the record first: pre-whitened or not, the jump between its ends is an impulse
    that MED locks onto."""
    if taps < 2 or iterations < 1:
        raise ValueError(f"taps must be >= 2 and iterations >= 1, got {taps}, {iterations}")
    x = jnp.asarray(x)
    x = x - jnp.mean(x)
    if x.shape[-1] < 4 * taps:
        raise ValueError(f"MED with {taps} taps needs at least {4 * taps} samples, got "
                         f"{x.shape[-1]}")
    r = _xcorr(x, x, taps)
    idx = jnp.abs(jnp.arange(taps)[:, None] - jnp.arange(taps)[None, :])
    big_r = r[idx] + 1e-12 * r[0] * jnp.eye(taps)
    chol = jax.scipy.linalg.cho_factor(big_r)
    f0 = jnp.zeros(taps).at[taps // 2].set(1.0)

    def step(_, f):
        y = _filter(x, f)
        b = _xcorr(y**3, x, taps)
        f = jax.scipy.linalg.cho_solve(chol, b) * jnp.sum(y**2) / jnp.sum(y**4)
        return f / jnp.linalg.norm(f)

    f = jax.lax.fori_loop(0, iterations, step, f0)
    return f, _filter(x, f)
