"""The simulated signal: what `simulate` returns."""

import diffrax
import equinox as eqx
from jaxtyping import Array, Bool, Float


G = 9.80665  # m/s^2 per g


class RESULTS(diffrax.RESULTS):
    """How a simulation ended, per batch member: diffrax's outcomes plus the project's.

    `RESULTS.successful` means the record is whole and finite. A failed member of a
    vmapped batch is flagged here and never aborts the others.
    """

    invalid_parameters = "model or operating parameters contain NaN or inf"
    step_too_coarse = (
        "the integration step is too coarse for the model's highest mode (lower "
        "SimulationConfig.dt_max)"
    )
    equilibrium_failed = "the static equilibrium (initial state) did not converge"
    nonfinite_state = "the integration produced NaN or inf (an unstable step or parameters)"
    runaway = "a displacement exceeded 0.1 m: the integration ran away"


class Signal(eqx.Module):
    """A simulated accelerometer record.

    **Fields:**

    - `t`: sample times in s, shape `(N,)`.
    - `acceleration`: resonator acceleration $\\ddot y_b$ in m/s$^2$, anti-aliased and
      sampled at `fs`, with sensor noise if asked for, shape `(N,)`.
    - `fs`: sampling rate in Hz (static).
    - `dt`: integration step in s on the fixed grid; with an adaptive
      `SimulationConfig.stepsize_controller`, the grid on which the solver's dense output
      was read before decimation (static).
    - `states`: the 10 states at the sample times, shape `(N, 10)`, or `None`.
    - `result`: `RESULTS` of this record (per batch member under `jax.vmap`): diffrax's
      outcome of the integration, or the first of `invalid_parameters`,
      `step_too_coarse`, `equilibrium_failed`, `nonfinite_state`, `runaway` that applies.
    - `equilibrium_ok`: whether the static-equilibrium solve for the initial state converged.
    """

    t: Float[Array, " N"]
    acceleration: Float[Array, " N"]
    fs: float = eqx.field(static=True)
    dt: float = eqx.field(static=True)
    states: Float[Array, "N 10"] | None
    result: RESULTS
    equilibrium_ok: Bool[Array, ""]

    @property
    def acceleration_g(self) -> Float[Array, " N"]:
        """Acceleration in g (the unit of the CWRU, FEMTO and IMS records)."""
        return self.acceleration / G

    @property
    def ok(self) -> Bool[Array, ""]:
        """True when the record is whole: `result` is `RESULTS.successful`."""
        return self.result == RESULTS.successful
