"""The simulated signal: what `simulate` returns."""

import diffrax
import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float


G = 9.80665  # m/s^2 per g


class Signal(eqx.Module):
    """A simulated accelerometer record.

    **Fields:**

    - `t`: sample times in s, shape `(N,)`.
    - `acceleration`: resonator acceleration $\\ddot y_b$ in m/s$^2$, anti-aliased and
      sampled at `fs`, with sensor noise if asked for, shape `(N,)`.
    - `fs`: sampling rate in Hz (static).
    - `dt`: integration step in s (static).
    - `states`: the 10 states at the sample times, shape `(N, 10)`, or `None`.
    - `result`: diffrax's `RESULTS` of the integration.
    - `equilibrium_ok`: whether the static-equilibrium solve for the initial state converged.
    """

    t: Float[Array, " N"]
    acceleration: Float[Array, " N"]
    fs: float = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    states: Float[Array, "N 10"] | None
    result: diffrax.RESULTS
    equilibrium_ok: Bool[Array, ""]

    @property
    def acceleration_g(self) -> Float[Array, " N"]:
        """Acceleration in g (the unit of the CWRU, FEMTO and IMS records)."""
        return self.acceleration / G

    @property
    def ok(self) -> Bool[Array, ""]:
        """True when the integration and the initial equilibrium both succeeded."""
        return jnp.logical_and(self.result == diffrax.RESULTS.successful, self.equilibrium_ok)
