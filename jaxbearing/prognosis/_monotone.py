r"""A monotone, differentiable interpolant in JAX (isotonic fit + PCHIP), and its inverse.

The physics-linked health indicator maps spall size to RMS through the degradation
simulation; the Bayesian model evaluates that map inside NUTS, so it must be JAX, smooth
enough for gradients and monotone (so that an RMS level names one spall size). SciPy's
`PchipInterpolator` is NumPy-only and interpax is outside our stack, so this file holds
the ~40 lines needed: pool-adjacent-violators to make noisy samples non-decreasing, then
the Fritsch-Carlson/PCHIP slopes (SciPy's formulas, ends included, tested equal to SciPy),
cubic Hermite evaluation and linear extrapolation with the end slopes. The inverse is an
`optimistix.Bisection` root find.

??? cite "Reference"
    F. N. Fritsch, R. E. Carlson, "Monotone piecewise cubic interpolation", SIAM J. Numer.
    Anal. 17 (1980) 238-246.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, ArrayLike, Float


def isotonic(y, w=None) -> np.ndarray:
    """Least-squares non-decreasing fit of `y` (pool adjacent violators), weights `w`."""
    y = np.asarray(y, dtype=float)
    w = np.ones_like(y) if w is None else np.asarray(w, dtype=float)
    blocks = []  # [mean, weight, count]
    for yi, wi in zip(y, w):
        blocks.append([yi, wi, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            m2, w2, n2 = blocks.pop()
            m1, w1, n1 = blocks.pop()
            blocks.append([(m1 * w1 + m2 * w2) / (w1 + w2), w1 + w2, n1 + n2])
    return np.concatenate([np.full(n, m) for m, _, n in blocks])


def _pchip_slopes(x, y):
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.zeros_like(y)
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    same = (np.sign(d[:-1]) * np.sign(d[1:]) > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 + w2) / (w1 / d[:-1] + w2 / d[1:])
    m[1:-1] = np.where(same, harmonic, 0.0)

    def edge(h0, h1, d0, d1):
        s = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if np.sign(s) != np.sign(d0):
            return 0.0
        if np.sign(d0) != np.sign(d1) and abs(s) > abs(3 * d0):
            return 3 * d0
        return s

    if x.size == 2:
        m[:] = d[0]
    else:
        m[0] = edge(h[0], h[1], d[0], d[1])
        m[-1] = edge(h[-1], h[-2], d[-1], d[-2])
    return m


class MonotoneInterpolant(eqx.Module):
    """Non-decreasing piecewise-cubic $y(x)$ through knots `(x, y)`; linear beyond them.

    Build it with `MonotoneInterpolant.fit(x, y)`, which makes noisy samples monotone
    first. Calling it is JAX (jit, vmap, grad). `inverse(level)` solves $y(x) =$ level.
    """

    x: Float[Array, " K"]
    y: Float[Array, " K"]
    slope: Float[Array, " K"]

    @classmethod
    def fit(cls, x: ArrayLike, y: ArrayLike, *, until_peak: bool = False
            ) -> "MonotoneInterpolant":
        """Isotonic fit of `y` against increasing `x`, then PCHIP through it.
        `until_peak` keeps only the samples up to the largest `y` (the rising branch),
        for a response that rises then falls. Plateaus of the isotonic fit are merged
        into one knot, so the result is strictly increasing and invertible."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim != 1 or x.shape != y.shape:
            raise ValueError(f"x and y must be 1-D of one length, got {x.shape}, {y.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("x or y contains NaN or inf")
        if np.any(np.diff(x) <= 0):
            raise ValueError("x must be strictly increasing")
        if until_peak:
            stop = int(np.argmax(y)) + 1
            x, y = x[:stop], y[:stop]
        fitted = isotonic(y)
        keep = np.concatenate([[True], np.diff(fitted) > 0])
        # Of each plateau keep its centre, so that the curve passes through its level.
        xs, ys = [], []
        start = 0
        for i in range(1, fitted.size + 1):
            if i == fitted.size or keep[i]:
                xs.append(np.mean(x[start:i]))
                ys.append(fitted[start])
                start = i
        xs, ys = np.asarray(xs), np.asarray(ys)
        if xs.size < 2:
            raise ValueError("the data do not increase: no monotone map to fit "
                             "(the indicator does not grow with the spall size)")
        return cls(jnp.asarray(xs), jnp.asarray(ys), jnp.asarray(_pchip_slopes(xs, ys)))

    def __call__(self, xq: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
        xq = jnp.asarray(xq, dtype=float)
        x, y, m = self.x, self.y, self.slope
        i = jnp.clip(jnp.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
        h = x[i + 1] - x[i]
        t = (xq - x[i]) / h
        t2, t3 = t * t, t * t * t
        inside = ((2 * t3 - 3 * t2 + 1) * y[i] + (t3 - 2 * t2 + t) * h * m[i]
                  + (-2 * t3 + 3 * t2) * y[i + 1] + (t3 - t2) * h * m[i + 1])
        below = y[0] + m[0] * (xq - x[0])
        above = y[-1] + m[-1] * (xq - x[-1])
        return jnp.where(xq < x[0], below, jnp.where(xq > x[-1], above, inside))

    def inverse(self, level, *, rtol: float | None = None, atol: float | None = None):
        """The $x$ in the knot range where the curve equals `level`.

        The knot interval holding `level` is found exactly (the knots' `y` increase);
        inside it an `optimistix.Bisection` solves the cubic in the interval's own units:
        the position $u \\in [0, 1]$, the residual over the interval's rise. `rtol`,
        `atol` apply there (default 64 machine epsilons of the knots' dtype, so float32
        converges too). The bisection stops when its bracket is below `atol + rtol u`
        and the residual below `atol`, so the error in $x$ is at most `(atol + rtol)`
        times the interval's width."""
        lo, hi = float(self.y[0]), float(self.y[-1])
        levels = np.asarray(level, dtype=float)
        if not np.all(np.isfinite(levels)):
            raise ValueError("level contains NaN or inf")
        if np.any(levels < lo) or np.any(levels > hi):
            raise ValueError(f"level {level!r} lies outside the fitted range "
                             f"[{lo:g}, {hi:g}]")
        eps = float(jnp.finfo(self.y.dtype).eps)
        rtol = 64 * eps if rtol is None else rtol
        atol = 64 * eps if atol is None else atol
        x, y, m = self.x, self.y, self.slope

        def solve(target):
            i = jnp.clip(jnp.searchsorted(y, target, side="right") - 1, 0, x.size - 2)
            h, rise = x[i + 1] - x[i], y[i + 1] - y[i]

            # The Hermite cubic relative to y[i], over the rise: every term is O(1), so
            # the residual's rounding stays near eps however large y is.
            gap, a, b = (y[i] - target) / rise, h * m[i] / rise, h * m[i + 1] / rise

            def residual(u, _):
                u2, u3 = u * u, u * u * u
                return gap + (3 * u2 - 2 * u3) + a * (u3 - 2 * u2 + u) + b * (u3 - u2)

            sol = optx.root_find(residual, optx.Bisection(rtol=rtol, atol=atol, flip=False),
                                 jnp.asarray(0.5, dtype=y.dtype),
                                 options={"lower": 0.0, "upper": 1.0}, max_steps=256)
            return x[i] + h * sol.value

        return jnp.vectorize(solve)(jnp.asarray(levels, dtype=y.dtype))
