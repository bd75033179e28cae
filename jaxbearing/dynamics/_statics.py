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
import jax.tree_util as jtu
import optimistix as optx
from jaxtyping import Array, Float

from ._model import BearingModel
from ._operating import OperatingConditions
from ._slip import SlipTable


_MICRON = 1e-6  # unknowns and residuals are in microns so that tolerances are meaningful


def _deflected(u):
    """The state with the shaft displaced by `u` microns from the pedestal at the origin."""
    return jnp.stack([u[0] * _MICRON, u[1] * _MICRON, 0.0, 0.0, 0.0])


def _unit_force(model):
    """A micron's contact force, kb (1 um)^(3/2), in N: the residual's unit."""
    return model.params.kb * _MICRON**1.5


def _residual(u, args):
    """Force balance of the bearing alone in units of `_unit_force`."""
    model, operating, slip, load, t = args
    fx, fy = model.contact_forces(t, _deflected(u), operating, slip)
    return jnp.stack([fx, fy + load]) / _unit_force(model)


def _energy(u, args):
    """The bearing's potential energy (hard contacts plus the load's) over a micron's work."""
    model, operating, slip, load, t = args
    q = _deflected(u)
    delta, _ = model.ball_deflections(t, q, operating, slip)
    hertz = jnp.sum(0.4 * model.params.kb * jnp.maximum(delta, 0.0) ** 2.5)
    return (hertz + load * q[1]) / (_unit_force(model) * _MICRON)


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
    load = jnp.asarray(load_n, dtype=float)
    positive = load > 0
    safe_load = jnp.where(positive, load, 1.0)  # double-where: no NaN gradient at W = 0
    live = (model, operating, slip, safe_load, t)

    # Start where the first ball to touch (clearance and spall depth included) is loaded
    # to Stribeck's Q_max = 5 W / Z: from a start with no ball in contact, the Jacobian
    # vanishes and Newton jumps away. At the centred shaft, -delta_j = c + spall depth.
    depth_max = (5.0 * safe_load / model.geometry.n_balls / model.params.kb) ** (2.0 / 3.0)
    delta0, phi = model.ball_deflections(t, jnp.zeros(5), operating, slip)
    down = -jnp.sin(phi)  # > 0 for balls below the centre, where the load pushes
    needed = jnp.where(down > 0.2, (depth_max - delta0) / jnp.where(down > 0.2, down, 1.0),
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
    frozen = jtu.tree_map(lambda x: jax.lax.stop_gradient(x) if eqx.is_array(x) else x, live)
    start = jax.lax.stop_gradient(jnp.stack([jnp.zeros_like(guess), guess]))
    rough = optx.minimise(_energy, optx.BFGS(rtol=1e-8, atol=1e-8), start, frozen,
                          max_steps=256, throw=False)
    start = jnp.where(jnp.all(jnp.isfinite(rough.value)), rough.value, start)
    polished = optx.least_squares(
        _residual,
        optx.LevenbergMarquardt(rtol=1e-12, atol=1e-12),
        start,
        frozen,
        max_steps=128,
        throw=False,
    )
    # A last Newton root-find from the polished point (it stops at once there) carries
    # the derivative: the implicit function theorem through the 2x2 force balance.
    # (Through the least-squares solve it came out non-finite at the default smoothing.)
    start = jax.lax.stop_gradient(
        jnp.where(jnp.all(jnp.isfinite(polished.value)), polished.value, start))
    sol = optx.root_find(_residual, optx.Newton(rtol=1e-12, atol=1e-12), start, live,
                         max_steps=16, throw=False)
    # Converged means balanced: the force error under 1e-9 of a micron's contact force.
    # Where Newton fails (a rank-one balance: one ball on the load line), the polished
    # point stands, balanced but without a derivative (there is none in the sliding
    # direction): it enters with stop_gradient, so no NaN leaks through the where.
    def balanced(u):
        return jnp.all(jnp.isfinite(u)) & (jnp.max(jnp.abs(_residual(u, live))) < 1e-9)

    newton_ok = balanced(sol.value)
    fallback = jax.lax.stop_gradient(polished.value)
    value = jnp.where(newton_ok, sol.value, fallback)
    ok = ~positive | newton_ok | balanced(fallback)
    d = jnp.where(positive, value * _MICRON, 0.0)
    return d, optx.RESULTS.where(ok, optx.RESULTS.successful,
                                 optx.RESULTS.nonlinear_max_steps_reached)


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
