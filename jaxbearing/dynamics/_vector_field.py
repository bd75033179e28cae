r"""The model's right-hand side, with its time-independent part computed once.

`BearingModel.vector_field(operating, slip, support)` returns a `VectorField`: the
parameters, the faults' `SpallTrack`s (caps and edge scales) and the cosines of the
balls' base angles, computed when it is built; its `__call__` is the diffrax vector field
that `simulate` integrates. `BearingModel.__call__`, `ball_deflections` and
`contact_forces` go through it too, so the physics is written once.

What one evaluation costs is set by XLA:CPU, in float64 (issue 15, measured on the
project's 2-core machine): a cosine or a log1p costs 20-28 ns per element, an exp 6 ns, a
tanh or a square root 2 ns, a multiply 0.5 ns. So

- the balls' contact directions come from one cosine-sine pair per evaluation: ball $j$
  sits at $\phi_j = \beta_j + a + \Delta_j$ (base angle, cage angle plus phase, slip
  offset), and $(\cos\phi_j, \sin\phi_j)$ is the rotation of the constant
  $(\cos\beta_j, \sin\beta_j)$ by $a$ and then by the small $\Delta_j$, whose sine and
  cosine are Taylor polynomials (`sincos_small`, exact to rounding for $|\Delta| \le 2$
  rad; the slip offsets are a few hundredths of a radian);
- the contact's smooth positive part and the spall edges are polynomials
  (`_switches.py`), $\delta_+^{3/2}$ is $\delta_+\sqrt{\delta_+}$ (`x**1.5` costs 10-17
  ns);
- XLA fuses a cheap-looking producer into each of its consumers and evaluates it per
  output element, so a cosine of the cage angle broadcast over 9 balls and read by three
  fused kernels ran 27 times (measured: 690 -> 86 ns per evaluation and particle once it
  ran once). `computed_once` puts the values every ball reads (the angles, their
  cosine and sine, the slip offsets) behind a conditional, which XLA does not fuse
  through. (`lax.optimization_barrier` did not stop it on XLA:CPU.) Under `vmap` over
  parameters the time stays unbatched and the conditional stays; were the time batched,
  it would become a select: the same values, only slower.

In float32 (`SimulationConfig(dtype="float32")`) the same code runs on the deviations of
`to_deviations` (`VectorField.in_deviations`): displacements from the initial state and
the resonator relative to the pedestal, so that no large constant is rounded at every
step; and per ball in float32 while the kinematics, one number per member (angles, load,
support point), stay float64 (`VectorField.astype`).
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._custom_types import State
from ._faults import SpallTrack
from ._operating import OperatingConditions
from ._parameters import ModelParameters
from ._slip import SlipTable
from ._switches import Smoothing, angle_as


# Taylor coefficients of sin(d)/d and cos(d) in powers of d^2, through d^18: the truncation
# error at |d| = 1 rad is 1/19! = 8e-18 (sine) and 1/20! = 4e-19 (cosine).
_SIN = tuple((-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 2))) for k in range(9))
_COS = tuple((-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 1))) for k in range(10))


def _horner(coefficients, x):
    acc = coefficients[-1]
    for c in coefficients[-2::-1]:
        acc = acc * x + c
    return acc


def sincos_small(d):
    """$(\\sin d, \\cos d)$ of a small angle `d` (rad), multiplies and adds only: Taylor
    polynomials at $d/2$ and the double-angle formulas, to rounding for $|d| \\le 2$ rad
    (7e-14 at 3 rad; a slip offset is a few hundredths, at most 2 rad for slip <= 0.1 and
    knots within 19 standard deviations on 6 balls)."""
    h = 0.5 * d
    h2 = h * h
    s, c = h * _horner(_SIN, h2), _horner(_COS, h2)
    return 2.0 * s * c, 1.0 - 2.0 * s * s


def computed_once(tree, t):
    """`tree` unchanged, behind a conditional on `t` that XLA cannot fuse through, so that
    its values are computed once per evaluation rather than inside every fused kernel
    that reads them (module docstring). Non-finite `t` gives NaN (every leaf is a float)."""
    def keep(x):
        return x

    def nan(x):
        return jax.tree_util.tree_map(lambda v: jnp.full_like(v, jnp.nan), x)

    return jax.lax.cond(jnp.isfinite(t), keep, nan, tree)


def resonator_acceleration(p: ModelParameters, y: State, offsets=None) -> Float[Array, ""]:
    """$\\ddot y_b$ (m/s$^2$), what the accelerometer measures, from the state alone (axis
    0 the states; per column in the batch-last layout); `offsets`: `y` is in the
    coordinates of `to_deviations`, and these are its origin's `origin_offsets`."""
    if offsets is None:
        return (-p.cr * (y[9] - y[8]) - p.kr * (y[4] - y[3])) / p.mr
    return (-p.cr * y[9] - p.kr * (y[4] + offsets[2])) / p.mr


def origin_offsets(origin):
    """The origin's shaft-to-pedestal gap $(x_s - x_p, y_s - y_p)$ and the resonator's
    deflection $y_b - y_p$ (m), differences of ~320 um displacements taken before a cast
    to float32 would round each to 3e-11 m."""
    return jnp.stack([origin[0] - origin[2], origin[1] - origin[3], origin[4] - origin[3]])


def to_deviations(y, origin):
    """The state `y` in coordinates that float32 can integrate: the displacements measured
    from `origin` (5 displacements, m; in `simulate`, the state at the start of each
    float32 piece of the run), and the resonator's displacement
    and velocity relative to the pedestal's (places 4 and 9). Axis 0 the states.

    Why: the pedestal and the shaft sit some 300 um below their unloaded places (the soft
    pedestal carries the load), and float32 keeps 300 um to 3e-11 m. Rounded to that at
    every step, the balls' gap (15 um, stiffness ~3e7 N/m) and the resonator's deflection
    (tens of nm, 5e9 N/m) gain force noise of 1e-3 N: 0.025 m/s^2 of accelerometer
    noise, more than a healthy bearing's whole signal. Measured from a nearby state the
    displacements are a few um, kept to 1e-13 m."""
    q = y[:5] - origin
    q = q.at[4].add(-q[3])
    return jnp.concatenate([q, y[5:].at[4].add(-y[8])])


def from_deviations(z, origin):
    """The inverse of `to_deviations`."""
    q = z[:5].at[4].add(z[3]) + origin
    return jnp.concatenate([q, z[5:].at[4].add(z[8])])


class VectorField(eqx.Module):
    """The 5-DOF model's right-hand side at fixed operating conditions, slip and support.

    Built by `BearingModel.vector_field`; `field(t, y, args)` (args ignored) is
    $\\dot y$ of the 10 states `(xs, ys, xp, yp, yb, vxs, vys, vxp, vyp, vyb)`.

    The same code evaluates a batch stored batch-last (`simulate_batch`): every leaf with
    a trailing batch axis, `y` of shape `(10, batch)`, the balls on axis 0 of the per-ball
    arrays `(n_balls, batch)`, one time for all. Written with NumPy broadcasting on the
    trailing axis, it serves one member (no batch axis) and the batch alike.
    """

    params: ModelParameters
    tracks: tuple[SpallTrack, ...]
    smoothing: Smoothing
    cage_order: Float[Array, ""]
    phase: Float[Array, ""]
    operating: OperatingConditions
    slip: SlipTable | None
    support: object  # SupportReference, or None where only the contacts are asked for
    n_balls: int = eqx.field(static=True)
    origin: Float[Array, "5"] | None = None  # `to_deviations`' origin; None: absolute
    offsets: Float[Array, "3"] | None = None  # `origin_offsets(origin)`

    def in_deviations(self, origin) -> "VectorField":
        """This field in the coordinates of `to_deviations` from `origin` (5
        displacements, m; `(5, batch)` batch-last): its state is `to_deviations(y,
        origin)` and its derivative that of the same map (`tests/dynamics/
        test_float32.py` checks the two to rounding); the support's positions are
        measured from the origin as well. What `SimulationConfig(dtype="float32")`
        integrates."""
        support = self.support
        if support is not None:
            support = eqx.tree_at(lambda s: s.positions, support,
                                  support.positions - origin[:2])
        return dataclasses.replace(self, support=support, origin=origin,
                                   offsets=origin_offsets(origin))

    def astype(self, dtype) -> "VectorField":
        """This field evaluated in `dtype` (float32: `SimulationConfig(dtype="float32")`).
        Every array is cast except the kinematics, which multiply the time: the speed and
        load profiles, the cage and ball-spin orders. Those stay float64, so that the
        angles and the load are computed in float64 from the time and reduced to one
        turn before the cast (in float32 the shaft angle at 1 s, 190 rad, would keep
        1e-5 rad, and a load profile's window average would lose 7e-3 N to
        cancellation by 1.5 s)."""
        def kinematics(f):  # (no iteration over f.tracks: tree_at wraps an empty tuple)
            return (f.operating, f.cage_order,
                    *(f.tracks[i].spin_order for i in range(len(self.tracks))))

        cast = jax.tree_util.tree_map(
            lambda x: x.astype(dtype) if eqx.is_inexact_array(x) else x, self)
        return eqx.tree_at(kinematics, cast, kinematics(self))

    @property
    def dtype(self):
        """The dtype of the states and of every per-ball quantity."""
        return jnp.result_type(self.params.kb)

    def _base(self, a):
        base = 2.0 * np.pi * np.arange(self.n_balls) / self.n_balls
        base = base.reshape(base.shape + (1,) * a.ndim)  # balls on axis 0
        return tuple(np.asarray(x, dtype=a.dtype) for x in (base, np.cos(base), np.sin(base)))

    def ball_angles(self, t):
        """Shaft angle (rad), ball angles (rad) and their cosines and sines at time `t`."""
        shaft = self.operating.shaft_angle(t)
        cage = self.cage_order * shaft
        a = cage + self.phase
        a = angle_as(a, self.dtype)  # float32 (`astype`): reduced in float64, then cast
        base, cos_base, sin_base = self._base(a)
        if self.slip is None:
            offsets = jnp.zeros((self.n_balls, *a.shape), dtype=a.dtype)
        else:
            # the knot lookup and interpolation once, not in each of the three kernels
            # that read it (the offsets, their sine, their cosine): 149 -> 139 ns per
            # evaluation and member, batch 64
            offsets = computed_once(self.slip.offsets(cage, self.params.slip), t)
        sin_d, cos_d = sincos_small(offsets)
        shaft, a, cos_a, sin_a, offsets, sin_d, cos_d = computed_once(
            (shaft, a, jnp.cos(a), jnp.sin(a), offsets, sin_d, cos_d), t)
        cos_0 = cos_base * cos_a - sin_base * sin_a  # the base angles turned by a
        sin_0 = sin_base * cos_a + cos_base * sin_a
        # then by each ball's slip offset
        cos_phi = cos_0 * cos_d - sin_0 * sin_d
        sin_phi = sin_0 * cos_d + cos_0 * sin_d
        return shaft, base + a + offsets, cos_phi, sin_phi

    def deflections(self, t, q):
        """Contact deflections $\\delta_j$ (m; positive means contact), ball angles (rad)
        and their cosines and sines, for the displacements `q` (the first 5 states)."""
        shaft, phi, cos_phi, sin_phi = self.ball_angles(t)
        depth = jnp.zeros_like(phi)
        for track in self.tracks:
            depth = depth + track.depth_reduction(phi, shaft)
        gap_x, gap_y = q[0] - q[2], q[1] - q[3]
        if self.origin is not None:  # deviations (`to_deviations`): the gap at the origin
            gap_x, gap_y = gap_x + self.offsets[0], gap_y + self.offsets[1]
        delta = gap_x * cos_phi + gap_y * sin_phi - self.params.c - depth
        return delta, phi, cos_phi, sin_phi

    def contact_forces(self, t, q):
        """Total contact force $(f_x, f_y)$ in N that the balls exert against the shaft."""
        delta, _, cos_phi, sin_phi = self.deflections(t, q)
        d = self.smoothing.positive_part(delta)
        # k_b delta_+^(3/2) (ball bearings), the root behind a double where: delta_+ is
        # exactly 0 out of contact, where d sqrt(d) would have a NaN gradient
        touching = d > 0
        root = jnp.sqrt(jnp.where(touching, d, 1.0))
        force = self.params.kb * jnp.where(touching, d * root, 0.0)
        force, cos_phi, sin_phi = computed_once((force, cos_phi, sin_phi), t)
        return jnp.sum(force * cos_phi, axis=0), jnp.sum(force * sin_phi, axis=0)

    def __call__(self, t, y: State, args=None) -> State:
        """$\\dot y$ (with `origin`, of the deviations `to_deviations` defines; the
        support's positions are then measured from the origin too)."""
        p = self.params
        xs, ys, xp, yp = y[0], y[1], y[2], y[3]
        vxs, vys, vxp, vyp, vyb = y[5], y[6], y[7], y[8], y[9]
        if self.origin is None:
            rel, vrel = y[4] - yp, vyb - vyp  # the resonator on the pedestal
        else:  # deviations: the pedestal's springs see its absolute place
            rel, vrel = y[4] + self.offsets[2], vyb
            xp, yp = xp + self.origin[2], yp + self.origin[3]
        fx, fy = self.contact_forces(t, y)
        # the load and the support point from the (float64) kinematics, in the state's dtype
        load = self.operating.load_n(t).astype(self.dtype)
        xs0, ys0 = self.support.at(self.operating, t).astype(self.dtype)
        a_xs = (-p.cs * vxs - p.ks * (xs - xs0) - fx) / p.ms
        a_ys = (-load - p.cs * vys - p.ks * (ys - ys0) - fy) / p.ms
        a_xp = (-p.cp * vxp - p.kp * xp + fx) / p.mp
        a_yp = (-p.cp * vyp - p.kp * yp + p.kr * rel + p.cr * vrel + fy) / p.mp
        a_yb = (-p.cr * vrel - p.kr * rel) / p.mr
        if self.origin is None:
            return jnp.stack([vxs, vys, vxp, vyp, vyb, a_xs, a_ys, a_xp, a_yp, a_yb])
        return jnp.stack([vxs, vys, vxp, vyp, vrel, a_xs, a_ys, a_xp, a_yp, a_yb - a_yp])
