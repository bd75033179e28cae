r"""Smoothed contact and spall switches.

The model's switches are step functions: Hertzian contact only for positive deflection,
and the spall depth only while a ball is over the spall. Step functions give zero or
undefined gradients, and diffrax expects smooth vector fields (diffrax #729, #363). Here
each switch has a smooth surrogate whose `sharpness` sets how close it is to the step;
`Smoothing(hard=True)` gives the exact step functions, used as the reference.

- Contact: $\delta_+ = \ell\,s(\delta/\ell)$ with $\ell = 10^{-8}\,\text{m} /
  \text{sharpness}$ (far below the micron deflections) and
  $s(x) = (x + 1)^3 (3 - x) / 16$ on $|x| < 1$, $0$ below, $x$ above: the integral of
  the cubic smoothstep, twice continuously differentiable, so $\delta_+^{3/2}$ is never
  a negative number to a fractional power and its gradient is finite everywhere; outside
  $\pm\ell$ it is the hard switch exactly. (It was $\ell\,\mathrm{softplus}(\delta/\ell)$:
  an exp and a log1p per ball cost 28 ns per element on XLA:CPU in float64, this
  polynomial about 1 ns, issue 15. A square-root smoothing, as cheap, has a tail
  $\ell^2/4|\delta|$ that moved the static equilibrium by 1e-13 m.)
- Spall edges: products of two smooth steps whose length along the surface is fixed
  (slope-equivalent to a sigmoid of length `EDGE_LENGTH / sharpness`; the angle is that
  length over the race or ball radius), whatever the spall's size. Each step is the C2
  quintic smoothstep $S(x) = 1/2 + x (15/16 - 5 x^2/8 + 3 x^4/16)$ on $|x| < 1$ (0
  below, 1 above) of the distance to the edge over $w = 3.75\,e$, $e$ =
  `EDGE_LENGTH / sharpness`: the slope at the edge of the sigmoid $\sigma(x/e)$ it
  replaced, a 10-90 % rise over $3.80\,e$ against the sigmoid's $4.39\,e$, and exactly
  0 or 1 beyond $\pm w$. (Two tanh per ball cost a sixth of an evaluation on XLA:CPU, issue 15; the
  polynomial a third of that.) The window's derivatives with respect to the spall's
  width and place are nonzero only while a ball is within $\pm w$ of an edge (with tanh,
  to about $\pm 37\,e$ before float64 saturated): at sharpness 16 the edge, 234 nm,
  passes in 0.13 us at 1797 rpm, and a 1 us step can step over it. An edge that grew
  with the spall (0.5 % of its width, as before) blunted the impacts of the large spalls
  of a degradation sweep: RMS 6-9 % below the hard switch at 2.5-3 mm.
  `experiments/smoothing_sweep.py` chose the length (with the sigmoid edges) on one
  group of a 0-3 mm sweep and measures it on others (see its header): at 1797 rpm the
  chosen edge passes in well under the 1 us step, so the smoothed impacts are as sharp
  as the step resolves, and gradients still flow through the smooth step. Rerun with the
  polynomial edges (2026-12-23) its rule picks 1 um; the default stays 0.5 um (README).
"""

import equinox as eqx
import jax.numpy as jnp

from .._checks import check_positive


CONTACT_LENGTH = 1e-8  # m, at sharpness 1
EDGE_LENGTH = 0.5e-6  # m along the race (or ball) surface, at sharpness 1
EDGE_HALF_WIDTH = 3.75  # the edge step's half-width in EDGE_LENGTH: the sigmoid's slope


class Smoothing(eqx.Module):
    """How sharp the contact and spall switches are.

    **Arguments:**

    - `sharpness`: 1 by default; the switches approach the hard step functions as it grows.
    - `hard`: static; `True` uses the exact step functions (reference only: their
      gradients are zero or undefined).
    """

    sharpness: float = 1.0
    hard: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        check_positive("sharpness", self.sharpness)

    def positive_part(self, delta):
        """Smoothed $\\max(\\delta, 0)$ for a deflection `delta` in m."""
        if self.hard:
            return jnp.maximum(delta, 0.0)
        length = CONTACT_LENGTH / self.sharpness
        x = jnp.clip(delta / length, -1.0, 1.0)
        inside = length * (x + 1.0) ** 3 * (3.0 - x) * (1.0 / 16.0)
        return jnp.where(delta >= length, delta, inside)  # >=: the clip halves the slope at l

    def edge_scale(self, radius):
        """Inverse (1/rad) of the edge's half-width $w$ = `EDGE_HALF_WIDTH` $e$ as an angle
        on a surface of `radius` (m), $e$ = `EDGE_LENGTH / sharpness`: the factor of
        `smooth_window`."""
        return self.sharpness * radius / (EDGE_HALF_WIDTH * EDGE_LENGTH)

    def window(self, angle, width, radius):
        """Smoothed indicator of $|\\text{angle}| < \\text{width}/2$ (angle wrapped), on a
        surface of `radius` (m), whose edges have the slope of a sigmoid
        `EDGE_LENGTH / sharpness` long (and reach 0 and 1 at 3.75 times that)."""
        return smooth_window(angle, width / 2, self.edge_scale(radius), self.hard)


def smoothstep(x):
    """The C2 quintic step: 0 for `x <= -1`, 1 for `x >= 1`,
    $1/2 + x (15/16 - 5 x^2/8 + 3 x^4/16)$ between (its first two derivatives vanish
    at $\\pm 1$)."""
    x = jnp.clip(x, -1.0, 1.0)
    x2 = x * x
    return 0.5 + x * (0.9375 + x2 * (-0.625 + 0.1875 * x2))


def smooth_window(angle, half_width, scale, hard: bool = False):
    """$S((r + h)/w)\\,S((h - r)/w)$ (`smoothstep` $S$) with $r$ the wrapped `angle`, $h$
    the `half_width` and `scale` $= 1/w$; `hard`: the step itself."""
    rel = wrap_angle(angle)
    if hard:
        return (jnp.abs(rel) < half_width).astype(rel.dtype)
    return smoothstep((rel + half_width) * scale) * smoothstep((half_width - rel) * scale)


def wrap_angle(angle):
    """Angle wrapped into $[-\\pi, \\pi]$ (by rounding: cheaper than a modulo)."""
    return angle - (2.0 * jnp.pi) * jnp.round(angle * (0.5 / jnp.pi))


def angle_as(angle, dtype):
    """`angle` (rad) in `dtype`: reduced to one turn first where the dtype changes (the
    float32 path's kinematics are float64, and a float32 cast of hundreds of radians
    would keep 1e-5 rad), unchanged where it does not."""
    if angle.dtype == dtype:
        return angle
    return wrap_angle(angle).astype(dtype)
