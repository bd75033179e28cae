r"""The 5-DOF bearing-pedestal model of Sawalhi & Randall (2008) as a diffrax vector field.

Degrees of freedom: shaft / inner race $(x_s, y_s)$, pedestal / outer race $(x_p, y_p)$
and a resonator $y_b$ on the pedestal standing for a high-frequency housing resonance,
where the accelerometer sits (`method.md` section 2, with erratum 3 corrected: the
contact forces act with opposite signs on the two races):

$$
\begin{aligned}
m_s \ddot x_s + c_s \dot x_s + k_s (x_s - x_s^0) + f_x &= 0 \\
m_s \ddot y_s + c_s \dot y_s + k_s (y_s - y_s^0) + f_y &= -W(t) \\
m_p \ddot x_p + c_p \dot x_p + k_p x_p - f_x &= 0 \\
m_p \ddot y_p + (c_p + c_r) \dot y_p + (k_p + k_r) y_p - k_r y_b - c_r \dot y_b - f_y &= 0 \\
m_r \ddot y_b + c_r (\dot y_b - \dot y_p) + k_r (y_b - y_p) &= 0
\end{aligned}
$$

with $f_x = \sum_j f_j \cos\phi_j$, $f_y = \sum_j f_j \sin\phi_j$,
$f_j = k_b\,\delta_{j+}^{3/2}$ and
$\delta_j = (x_s - x_p)\cos\phi_j + (y_s - y_p)\sin\phi_j - c - \beta_j C_d$.
The shaft support acts about the shaft's loaded static position
$(x_s^0, y_s^0)(W(t))$ (`_support.py`), so the balls carry the load $W$ and the pedestal
spring $k_p$ takes it to the ground.
Ball $j$ sits at $\phi_j = 2\pi j/n + \theta_c(t) + \phi_0 + \Delta\phi_j$ with the cage
angle $\theta_c = \tfrac{1}{2}(1 - r)\,\theta_s(t)$ and $\theta_s$ the exact integral of
the shaft speed.

??? cite "Reference"
    N. Sawalhi, R. B. Randall, "Simulating gear and bearing interactions in the presence of
    faults: Part I. The combined gear bearing dynamic model and the simulation of localised
    bearing faults", Mechanical Systems and Signal Processing 22 (2008) 1924-1951.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._checks import is_concrete, show
from .._custom_types import State
from ._faults import AbstractFault
from ._geometry import BearingGeometry
from ._operating import OperatingConditions
from ._parameters import ModelParameters
from ._slip import SlipTable
from ._switches import Smoothing
from ._vector_field import VectorField, resonator_acceleration


def _deeper_than(depth, diameter) -> bool:
    """Whether a concrete spall depth exceeds a concrete ball diameter (False for traced
    values: inside `jit` nothing is checked)."""
    if not (is_concrete(depth) and is_concrete(diameter)):
        return False
    try:
        return bool(np.any(np.asarray(depth, dtype=float) > float(np.asarray(diameter))))
    except jax.errors.ConcretizationTypeError:  # a value that is traced after all
        return False


class BearingModel(eqx.Module):
    """Geometry, physical parameters, faults and switch smoothing of one bearing.

    **Arguments:**

    - `geometry`: a `BearingGeometry` (see `BEARINGS` for presets).
    - `params`: `ModelParameters` (defaults: `ModelParameters.for_bearing(geometry)`).
    - `faults`: a tuple of faults (`OuterRaceFault`, `InnerRaceFault`, `BallFault`); empty
      for a healthy bearing, several for simultaneous faults.
    - `smoothing`: `Smoothing` of the contact and spall switches.
    - `phase`: initial cage angle $\\phi_0$ in rad.

    Calling the model, `model(t, y, args)` with
    `args = (operating, slip_table, support_reference)`, is the diffrax vector field of the
    10-dimensional first-order state
    `(xs, ys, xp, yp, yb, vxs, vys, vxp, vyp, vyb)`.
    """

    geometry: BearingGeometry
    params: ModelParameters
    faults: tuple[AbstractFault, ...] = ()
    smoothing: Smoothing = Smoothing()
    phase: float = 0.0

    def __check_init__(self):
        if not isinstance(self.faults, tuple):
            raise ValueError("faults must be a tuple of fault objects (use () for none)")
        for fault in self.faults:
            if not isinstance(fault, AbstractFault):
                raise ValueError(f"not a fault: {fault!r}")
            d, depth = self.geometry.ball_diameter, fault.depth
            if _deeper_than(depth, d):
                raise ValueError(
                    f"spall depth {show(depth)} m is deeper than the ball's diameter "
                    f"({float(d) * 1e3:.3g} mm): no spall is that deep (plausible: 1 um to "
                    "a few mm)")

    @classmethod
    def default(cls, geometry: BearingGeometry, faults=(), **param_overrides):
        """The project's default parameters for `geometry` with `faults`."""
        return cls(geometry, ModelParameters.for_bearing(geometry, **param_overrides), faults)

    def vector_field(self, operating: OperatingConditions, slip: SlipTable | None,
                     support=None) -> VectorField:
        """The right-hand side at these operating conditions, `slip` (a `SlipTable`, or
        None for balls locked to the cage) and shaft `support` (a `SupportReference`;
        None where only the contacts are asked for), with every time-independent
        quantity computed once (`_vector_field.py`)."""
        if slip is not None and not isinstance(slip, SlipTable):
            raise TypeError(f"slip must be a SlipTable or None, got {type(slip).__name__}")
        tracks = tuple(f.track(self.geometry, self.smoothing) for f in self.faults)
        return VectorField(self.params, tracks, self.smoothing,
                           jnp.asarray(self.geometry.cage_order, dtype=float),
                           jnp.asarray(self.phase, dtype=float), operating, slip, support,
                           self.geometry.n_balls)

    def ball_angles(self, t, operating: OperatingConditions, slip: SlipTable):
        """Shaft angle (rad) and the angle of every ball (rad) at time `t`. `slip` is a
        `SlipTable`, or None for balls locked to the cage (no slip)."""
        shaft, phi, _, _ = self.vector_field(operating, slip).ball_angles(t)
        return shaft, phi

    def ball_deflections(self, t, q, operating, slip) -> tuple[Array, Array]:
        """Contact deflections $\\delta_j$ (m; positive means contact) and ball angles (rad)."""
        delta, phi, _, _ = self.vector_field(operating, slip).deflections(t, q)
        return delta, phi

    def contact_forces(self, t, q, operating, slip) -> tuple[Array, Array]:
        """Total contact force $(f_x, f_y)$ in N that the balls exert against the shaft."""
        return self.vector_field(operating, slip).contact_forces(t, q)

    def __call__(self, t, y: State, args) -> State:
        operating, slip, support = args
        return self.vector_field(operating, slip, support)(t, y)

    def resonator_acceleration(self, y: State) -> Float[Array, ""]:
        """$\\ddot y_b$ (m/s$^2$), what the accelerometer measures, from the state alone."""
        return resonator_acceleration(self.params, y)

    def mechanical_energy(self, t, y: State, operating, slip, support) -> Float[Array, ""]:
        """Kinetic + elastic + contact + load potential energy (J).

        Its rate is $\\partial E/\\partial t$ (moving ball angles and spalls, a varying
        load and support position) minus `dissipated_power`; with zero damping and zero
        speed it is conserved. The contact potential is $\\tfrac{2}{5} k_b \\delta_+^{5/2}$
        with the hard positive part: exact for `Smoothing(hard=True)`; with the default
        smoothing it differs by less than $k_b \\ell^{5/2} \\approx 10^{-10}$ J.
        """
        p = self.params
        q, v = y[:5], y[5:]
        kinetic = 0.5 * (p.ms * (v[0] ** 2 + v[1] ** 2) + p.mp * (v[2] ** 2 + v[3] ** 2))
        kinetic = kinetic + 0.5 * p.mr * v[4] ** 2
        xs0, ys0 = support.at(operating, t)
        elastic = 0.5 * p.ks * ((q[0] - xs0) ** 2 + (q[1] - ys0) ** 2)
        elastic = elastic + 0.5 * p.kp * (q[2] ** 2 + q[3] ** 2)
        elastic = elastic + 0.5 * p.kr * (q[4] - q[3]) ** 2
        delta, _ = self.ball_deflections(t, q, operating, slip)
        contact = jnp.sum(0.4 * p.kb * jnp.maximum(delta, 0.0) ** 2.5)
        load = operating.load_n(t) * q[1]
        return kinetic + elastic + contact + load

    def dissipated_power(self, y: State) -> Float[Array, ""]:
        """Power (W) the dampers take out of the motion at state `y`."""
        p = self.params
        v = y[5:]
        shaft = p.cs * (v[0] ** 2 + v[1] ** 2)
        return shaft + p.cp * (v[2] ** 2 + v[3] ** 2) + p.cr * (v[4] - v[3]) ** 2

    def linear_modes_hz(self) -> dict[str, np.ndarray]:
        """Undamped natural frequencies (Hz) of the subsystems without ball contact.

        `"pedestal_x"`: $\\sqrt{k_p/m_p}$; `"pedestal_resonator_y"`: the two modes of the
        pedestal-resonator pair in $y$ (the intended 174 Hz and 15 kHz); `"shaft"`:
        $\\sqrt{k_s/m_s}$. Concrete parameters only.
        """
        p = self.params
        mp, mr, kp, kr = (float(p.mp), float(p.mr), float(p.kp), float(p.kr))
        m = np.diag([mp, mr])
        k = np.array([[kp + kr, -kr], [-kr, kr]])
        w2 = np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)
        return {
            "pedestal_x": np.sqrt(kp / mp) / (2 * np.pi),
            "pedestal_resonator_y": np.sqrt(w2) / (2 * np.pi),
            "shaft": np.sqrt(float(p.ks) / float(p.ms)) / (2 * np.pi),
        }
