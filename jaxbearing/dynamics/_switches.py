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
- Spall edges: products of sigmoids whose width is `0.005 / sharpness` of the spall
  width. At 1797 rpm an outer-race edge then takes about 3 us to pass, well under the
  67 us period of the 15 kHz resonance, so impacts stay impulsive: RMS within 0.7 % and
  kurtosis within 4 % of the hard switch (0.5 % at sharpness 4; with edges at 5 % of
  the width, kurtosis halves). A step of 1 us still resolves the edge.
"""

import equinox as eqx
import jax
import jax.numpy as jnp

from .._checks import check_positive


CONTACT_LENGTH = 1e-8  # m, at sharpness 1
EDGE_FRACTION = 0.005  # of the spall width, at sharpness 1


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

    def window(self, angle, width):
        """Smoothed indicator of $|\\text{angle}| < \\text{width}/2$ (angle wrapped)."""
        rel = wrap_angle(angle)
        if self.hard:
            return (jnp.abs(rel) < width / 2).astype(rel.dtype)
        edge = EDGE_FRACTION * width / self.sharpness
        return jax.nn.sigmoid((rel + width / 2) / edge) * jax.nn.sigmoid((width / 2 - rel) / edge)


def wrap_angle(angle):
    """Angle wrapped into $[-\\pi, \\pi)$."""
    return jnp.mod(angle + jnp.pi, 2.0 * jnp.pi) - jnp.pi
