"""Static equilibrium of the 5-DOF model under the radial load, by Newton's method."""

import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float

from ._model import BearingModel
from ._operating import OperatingConditions
from ._slip import SlipTable


_MICRON = 1e-6  # unknowns and residuals are in microns so that tolerances are meaningful


def static_equilibrium(
    model: BearingModel,
    operating: OperatingConditions,
    t: float = 0.0,
    slip: SlipTable | None = None,
    *,
    throw: bool = True,
) -> tuple[Float[Array, "5"], Array]:
    """Displacements `(xs, ys, xp, yp, yb)` in m where all forces balance at time `t`.

    Solves the model's equations with zero velocity and acceleration by
    `optimistix.Newton` (rtol = atol = 1e-12 in microns, unknowns and residuals alike:
    each force balance is divided by its stiffness). Differentiable with respect to
    the parameters through the implicit function theorem.

    **Returns:** the displacements and the optimistix `RESULTS` of the solve.
    """
    slip = SlipTable.zeros(model.geometry.n_balls) if slip is None else slip
    p = model.params

    def residual(u, _):
        q = u * _MICRON
        fx, fy = model.contact_forces(t, q, operating, slip)
        load = operating.load_n(t)
        forces = jnp.stack(
            [
                p.ks * q[0] + fx,
                p.ks * q[1] + fy + load,
                p.kp * q[2] - fx,
                (p.kp + p.kr) * q[3] - p.kr * q[4] - fy,
                p.kr * (q[4] - q[3]),
            ]
        )
        # Each force balance over its own stiffness: a residual in microns of displacement.
        # In newtons, the rounding floor of kr * q (~1e-11 N) sits above any useful atol,
        # and Newton could stop on max_steps at an exact root.
        stiffness = jnp.stack([p.ks, p.ks, p.kp, p.kp + p.kr, p.kr])
        return forces / (stiffness * _MICRON)

    sol = optx.root_find(
        residual,
        optx.Newton(rtol=1e-12, atol=1e-12),
        jnp.zeros(5),
        max_steps=128,
        throw=throw,
    )
    return sol.value * _MICRON, sol.result
