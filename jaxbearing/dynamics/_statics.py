r"""Static equilibrium: the bearing carries the radial load.

The shaft support ($k_s$) acts about the shaft's loaded static position (see
`_support.py`), so in static equilibrium the balls carry the whole load $W$ and the
pedestal spring $k_p$ takes it to the ground. The equilibrium therefore splits into

- the bearing alone: the relative displacement $d = (x_s - x_p, y_s - y_p)$ at which the
  ball forces balance the load, $f_x(d) = 0$, $f_y(d) = -W$ (2 unknowns);
- the linear rest, in closed form: $x_p = 0$, $y_p = y_b = -W / k_p$.
"""

import equinox as eqx
import jax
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

    From Stribeck's estimate (the first ball to touch carries $5 W / Z$), BFGS minimises
    the bearing's potential energy, Levenberg-Marquardt polishes the force balance, and a
    last Newton root-find carries the derivative (optimistix's implicit function theorem,
    forward and reverse mode); success means the forces balance to 1e-9 of a micron's
    force. The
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

    # Start where the first ball to touch (clearance and spall depth included) is loaded
    # to Stribeck's Q_max = 5 W / Z: from a start with no ball in contact, the Jacobian
    # vanishes and Newton jumps away.
    q_max = 5.0 * safe_load / model.geometry.n_balls
    depth_max = (q_max / p.kb) ** (2.0 / 3.0)
    _, phi = model.ball_angles(t, operating, slip)
    reach = jnp.zeros_like(phi)
    for fault in model.faults:
        shaft = operating.shaft_angle(t)
        reach = reach + fault.depth_reduction(phi, shaft, model.geometry, model.smoothing)
    down = -jnp.sin(phi)  # > 0 for balls below the centre, where the load pushes
    needed = jnp.where(down > 0.2, (p.c + reach + depth_max) / jnp.where(down > 0.2, down, 1.0),
                       jnp.inf)
    guess = -jnp.min(needed) / _MICRON
    # The equilibrium minimises the bearing's potential energy, sum 2/5 kb delta_+^(5/2) +
    # W dy, a convex function of d: BFGS with a line search on it slides the shaft along
    # the flat valleys where a single ball touches (there the force balance's Jacobian has
    # rank one and Newton diverges) into the right contact set. Levenberg-Marquardt on the
    # force balance itself (the smoothed contacts the dynamics use) then polishes it.
    # BFGS and Levenberg-Marquardt only find the point; they see constants, so that no
    # derivative (reverse or forward mode) runs through their adjoints. The final Newton
    # step below carries the derivative.
    frozen = jax.lax.stop_gradient(eqx.filter((model, operating, slip, safe_load, t),
                                              eqx.is_array))
    frozen = eqx.combine(frozen, eqx.filter((model, operating, slip, safe_load, t),
                                            eqx.is_array, inverse=True))
    f_model, f_operating, f_slip, f_load, f_t = frozen
    f_unit = f_model.params.kb * _MICRON**1.5

    def energy(u, _):
        q = jnp.stack([u[0] * _MICRON, u[1] * _MICRON, 0.0, 0.0, 0.0])
        delta, _ = f_model.ball_deflections(f_t, q, f_operating, f_slip)
        hertz = jnp.sum(0.4 * f_model.params.kb * jnp.maximum(delta, 0.0) ** 2.5)
        return (hertz + f_load * q[1]) / (f_unit * _MICRON)

    def frozen_residual(u, _):
        q = jnp.stack([u[0] * _MICRON, u[1] * _MICRON, 0.0, 0.0, 0.0])
        fx, fy = f_model.contact_forces(f_t, q, f_operating, f_slip)
        return jnp.stack([fx, fy + f_load]) / f_unit

    start = jax.lax.stop_gradient(jnp.stack([jnp.zeros_like(guess), guess]))
    rough = optx.minimise(energy, optx.BFGS(rtol=1e-8, atol=1e-8), start, max_steps=256,
                          throw=False)
    start = jnp.where(jnp.all(jnp.isfinite(rough.value)), rough.value, start)
    polished = optx.least_squares(
        frozen_residual,
        optx.LevenbergMarquardt(rtol=1e-12, atol=1e-12),
        start,
        max_steps=128,
        throw=False,
    )
    # A last Newton root-find from the polished point (it stops at once there) carries
    # the derivative: the implicit function theorem through the 2x2 force balance.
    # (Through the least-squares solve it came out non-finite at the default smoothing.)
    start = jax.lax.stop_gradient(
        jnp.where(jnp.all(jnp.isfinite(polished.value)), polished.value, start))
    sol = optx.root_find(residual, optx.Newton(rtol=1e-12, atol=1e-12), start,
                         max_steps=16, throw=False)
    # Converged means balanced: the force error under 1e-9 of a micron's contact force.
    # Where Newton fails (a rank-one balance: one ball on the load line), the polished
    # point stands, balanced but without a derivative (there is none in the sliding
    # direction): it enters with stop_gradient, so no NaN leaks through the where.
    def balanced(u):
        return jnp.all(jnp.isfinite(u)) & (jnp.max(jnp.abs(residual(u, None))) < 1e-9)

    newton_ok = balanced(sol.value)
    fallback = jax.lax.stop_gradient(polished.value)
    value = jnp.where(newton_ok, sol.value, fallback)
    ok = newton_ok | balanced(fallback)
    sol = eqx.tree_at(lambda s: (s.value, s.result), sol, (value, optx.RESULTS.where(
        ok, optx.RESULTS.successful, optx.RESULTS.nonlinear_max_steps_reached)))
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
    """Displacements `(xs, ys, xp, yp, yb)` in m where the balls, at their angles at time
    `t`, carry the load $W(t)$ (`bearing_deflection`), the pedestal sits at $-W/k_p$ and
    the shaft support is unloaded. At t = 0 (with a constant load) this is the rest point
    of the vector field, from which `simulate` starts; at later times the support point
    stays where the t = 0 ball angles put it, so the support carries the few newtons by
    which the bearing's compliance has varied since. Differentiable with respect to the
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
                         "static equilibrium: the bearing's force balance did not converge")
    return q, result
