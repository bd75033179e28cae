r"""Where the shaft support is unloaded: the shaft's loaded static position.

`load_n` is the radial load the *bearing* carries. The shaft's own support $(k_s, c_s)$
stands for the stiffness and damping the rest of the rotor adds to the shaft's motion; it
carries no static load. So $k_s$ acts about the shaft's loaded static position
$q_s^0(W)$, the position at which the balls alone carry $W$:

$$ m_s \ddot{\mathbf q}_s + c_s \dot{\mathbf q}_s + k_s (\mathbf q_s - \mathbf q_s^0(W(t)))
   + \mathbf f = (0, -W(t)). $$

(With $k_s$ tied to the ground at $\mathbf q_s = 0$ instead, as in the thesis's reading of
Sawalhi & Randall, $k_s = 9.2\times10^7$ N/m in parallel with the soft pedestal took 97 %
of the load, and the balls carried ~3 % of what the user named.)

$\mathbf q_s^0(W) = (d_x(W),\; -W/k_p + d_y(W))$, where $d$ is the bearing's own static
deflection (`bearing_deflection`, ball angles and faults at $t = 0$). A constant load needs
one solve; a load profile is tabulated at `NODES` loads spread over its range (uniform in
$((W - W_\min)/(W_\max - W_\min))^{2/3}$, along which $d$ is nearly linear since
$d \propto W^{2/3}$ without clearance) and interpolated linearly, so quasi-static load
changes also pass through the balls. The support point follows the load averaged over a
centred `WINDOW` of 10 ms (`at`), seven periods of the loaded bearing's lowest mode
(~700 Hz at 1 kN): load changes slower than that pass through the balls, faster ones
are shared between the balls and the support, as the rest of a rotor would share them.
(Following $W(t)$ itself, the support point, which sags with the pedestal by $W/k_p$,
would drive the shaft with $(1 + k_s/k_p) \approx 31$ times a fast load change.) As the
balls move from their t = 0 positions, the bearing's compliance varies slightly (the
varying-compliance vibration); $k_s$ resists that dynamic part.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float

from ._model import BearingModel
from ._operating import OperatingConditions, take_columns
from ._slip import SlipTable
from ._statics import bearing_deflection


NODES = 16  # loads tabulated for a varying load profile
WINDOW = 0.01  # s: the support point follows the load averaged over this centred window


class SupportReference(eqx.Module):
    """The shaft's loaded static position $(x_s^0, y_s^0)$ in m as a function of load.

    Built by `SupportReference.tabulate`; `position(load_n)` interpolates it. In the
    batch-last layout of `simulate_batch`, `positions` is `(nodes, 2, batch)`.
    """

    load_lo: Float[Array, ""]
    load_span: Float[Array, ""]
    positions: Float[Array, "nodes 2"]

    @classmethod
    def tabulate(
        cls, model: BearingModel, operating: OperatingConditions, slip: SlipTable
    ) -> tuple["SupportReference", Array]:
        """Solve the bearing's statics at the loads of `operating`'s profile.

        **Returns:** the reference and whether every solve converged.
        """
        values = operating.load_n.values
        constant = values.shape[-1] == 1  # static: the profile's number of knots
        lo, hi = jnp.min(values), jnp.max(values)
        s = jnp.zeros(1) if constant else jnp.linspace(0.0, 1.0, NODES)
        loads = lo + (hi - lo) * s**1.5

        def one(load):
            d, result = bearing_deflection(model, operating, load, 0.0, slip)
            return jnp.stack([d[0], d[1] - load / model.params.kp]), result

        if constant:  # one solve: no batched loop (a smaller program, compiled faster)
            position, result = one(loads[0])
            positions, ok = position[None], result == optx.RESULTS.successful
        else:
            positions, results = jax.vmap(one)(loads)
            ok = jnp.all(results == optx.RESULTS.successful)
        return cls(lo, hi - lo, positions), ok

    def at(self, operating: OperatingConditions, t) -> Float[Array, "2"]:
        """The support point $(x_s^0, y_s^0)$ in m at time `t`: at the load averaged over
        the centred `WINDOW`."""
        return self.position(operating.load_n.average(t, WINDOW))

    def position(self, load_n: Float[Array, ""]) -> Float[Array, "2"]:
        """$(x_s^0, y_s^0)$ in m at load `load_n` (N)."""
        nodes = self.positions.shape[0]
        if nodes == 1:
            return self.positions[0]
        span = jnp.where(self.load_span > 0, self.load_span, 1.0)
        u = jnp.clip((load_n - self.load_lo) / span, 0.0, 1.0)
        safe = jnp.where(u > 0, u, 1.0)  # double-where: u^(2/3) has no gradient at 0
        s = jnp.where(u > 0, safe ** (2.0 / 3.0), 0.0)
        if self.positions.ndim > 2:  # a batch-last batch (`simulate_batch`): by columns
            x = s * (nodes - 1)
            k = jnp.clip(jnp.floor(x), 0, nodes - 2).astype(jnp.int32)
            w = x - k
            return jnp.stack([(1.0 - w) * take_columns(self.positions[:, i], k)
                              + w * take_columns(self.positions[:, i], k + 1)
                              for i in range(2)])
        grid = jnp.linspace(0.0, 1.0, nodes, dtype=self.positions.dtype)
        return jnp.stack(
            [jnp.interp(s, grid, self.positions[:, 0]), jnp.interp(s, grid, self.positions[:, 1])]
        )
