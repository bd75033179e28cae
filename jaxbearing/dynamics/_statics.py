r"""Static equilibrium: the bearing carries the radial load.

The shaft support ($k_s$) acts about the shaft's loaded static position (see
`_support.py`), so in static equilibrium the balls carry the whole load $W$ and the
pedestal spring $k_p$ takes it to the ground. The equilibrium therefore splits into

- the bearing alone: the relative displacement $d = (x_s - x_p, y_s - y_p)$ at which the
  ball forces balance the load, $f_x(d) = 0$, $f_y(d) = -W$ (a 2-unknown Newton solve);
- the linear rest, in closed form: $x_p = 0$, $y_p = y_b = -W / k_p$.
"""

import equinox as eqx
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float

from ._model import BearingModel
from ._operating import OperatingConditions
from ._slip import SlipTable


_MICRON = 1e-6  # unknowns and residuals are in microns so that tolerances are meaningful


def bearing_deflection(
    model: BearingModel,
    operating: OperatingConditions,
    load_n: Float[Array, ""],
    t=0.0,
    slip: SlipTable | None = None,
) -> tuple[Float[Array, "2"], Array]:
    """Relative shaft-to-pedestal displacement `(dx, dy)` in m at which the balls (at their
    angles at time `t`, with the faults) carry the radial load `load_n` (N) in $-y$.

    Newton (optimistix, rtol = atol = 1e-10 in microns) from Stribeck's estimate: the most
    loaded ball carries $5 W / Z$, so $d_y \\approx -(c + (5W/(Z k_b))^{2/3})$. The
    residual is the force balance in units of a micron of deflection,
    $k_b (1\\,\\mu\\text{m})^{3/2}$ (about 9 N for a 6205), so its rounding floor sits far
    below the tolerance at any load. Zero load gives $d = 0$ (the shaft centred in the
    clearance). **Returns:** `(d, result)`.
    """
    slip = SlipTable.zeros(model.geometry.n_balls) if slip is None else slip
    p = model.params
    load = jnp.asarray(load_n, dtype=float)
    positive = load > 0
    safe_load = jnp.where(positive, load, 1.0)  # double-where: no NaN gradient at W = 0
    unit_force = p.kb * _MICRON**1.5

    def residual(u, _):
        q = jnp.stack([u[0] * _MICRON, u[1] * _MICRON, 0.0, 0.0, 0.0])
        fx, fy = model.contact_forces(t, q, operating, slip)
        return jnp.stack([fx, fy + safe_load]) / unit_force

    q_max = 5.0 * safe_load / model.geometry.n_balls
    guess = -(p.c + (q_max / p.kb) ** (2.0 / 3.0)) / _MICRON
    sol = optx.root_find(
        residual,
        optx.Newton(rtol=1e-10, atol=1e-10),
        jnp.stack([jnp.zeros_like(guess), guess]),
        max_steps=64,
        throw=False,
    )
    d = jnp.where(positive, sol.value * _MICRON, 0.0)
    result = optx.RESULTS.where(positive, sol.result, optx.RESULTS.successful)
    return d, result


def static_equilibrium(
    model: BearingModel,
    operating: OperatingConditions,
    t: float = 0.0,
    slip: SlipTable | None = None,
    *,
    throw: bool = True,
) -> tuple[Float[Array, "5"], Array]:
    """Displacements `(xs, ys, xp, yp, yb)` in m where all forces balance at time `t`.

    The balls carry the load $W(t)$ (`bearing_deflection`), the pedestal sits at
    $-W/k_p$ and the shaft support is unloaded. Differentiable with respect to the
    parameters (optimistix's implicit function theorem).

    **Returns:** the displacements and the optimistix `RESULTS` of the bearing's solve;
    with `throw=True` a failed solve raises.
    """
    load = operating.load_n(t)
    d, result = bearing_deflection(model, operating, load, t, slip)
    yp = -load / model.params.kp
    q = jnp.stack([d[0], yp + d[1], jnp.zeros_like(yp), yp, yp])
    if throw:
        q = eqx.error_if(q, result != optx.RESULTS.successful,
                         "static equilibrium: the bearing's Newton solve did not converge")
    return q, result
