r"""Smoothed contact and spall switches.

The model's switches are step functions: Hertzian contact only for positive deflection,
and the spall depth only while a ball is over the spall. Step functions give zero or
undefined gradients, and diffrax expects smooth vector fields (diffrax #729, #363). Here
each switch has a smooth surrogate whose `sharpness` sets how close it is to the step;
`Smoothing(hard=True)` gives the exact step functions, used as the reference.

- Contact: $\delta_+ = \ell\,\mathrm{softplus}(\delta / \ell)$ with
  $\ell = 10^{-8}\,\text{m} / \text{sharpness}$ (far below the micron deflections), so
  $\delta_+^{3/2}$ is never a negative number to a fractional power and its gradient is
  finite everywhere.
- Spall edges: products of sigmoids whose length along the surface is fixed,
  `EDGE_LENGTH / sharpness` (the angle is that length over the race or ball radius),
  whatever the spall's size. An edge that grew with the spall (0.5 % of its width, as
  before) blunted the impacts of the large spalls of a degradation sweep: RMS 6-9 %
  below the hard switch at 2.5-3 mm. `experiments/smoothing_sweep.py` chose the length
  on one group of a 0-3 mm sweep and measures it on others (see its header): at 1797 rpm
  the chosen edge passes in well under the 1 us step, so the smoothed impacts are as
  sharp as the step resolves, and gradients still flow through the sigmoid.
"""

import equinox as eqx
import jax
import jax.numpy as jnp

from .._checks import check_positive


CONTACT_LENGTH = 1e-8  # m, at sharpness 1
EDGE_LENGTH = 0.5e-6  # m along the race (or ball) surface, at sharpness 1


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
        return length * jax.nn.softplus(delta / length)

    def window(self, angle, width, radius):
        """Smoothed indicator of $|\\text{angle}| < \\text{width}/2$ (angle wrapped), on a
        surface of `radius` (m), whose edges are `EDGE_LENGTH / sharpness` long."""
        rel = wrap_angle(angle)
        if self.hard:
            return (jnp.abs(rel) < width / 2).astype(rel.dtype)
        edge = EDGE_LENGTH / (self.sharpness * radius)
        return jax.nn.sigmoid((rel + width / 2) / edge) * jax.nn.sigmoid((width / 2 - rel) / edge)


def wrap_angle(angle):
    """Angle wrapped into $[-\\pi, \\pi)$."""
    return jnp.mod(angle + jnp.pi, 2.0 * jnp.pi) - jnp.pi
