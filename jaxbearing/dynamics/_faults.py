r"""Localized spalls on the outer race, the inner race and one ball.

Each fault returns, for every ball, the depth $\beta_j C_d$ by which it reduces that
ball's contact deflection (`method.md` section 2). Widths are angles: for the races, the
angle the spall spans at the bearing centre (ball-centre angle); for a ball, the angle it
spans at the ball centre.

A ball cannot drop deeper into a spall than the curvatures of the ball and the race
allow: the effective depth is $\min(C_d, h_\text{cap})$, where $h_\text{cap}$ is how far
the ball centre moves when the ball touches both edges of the gap. With the ball radius
$r_b = D_b/2$, the race radii $R_o = (D_p + D_b)/2$ (concave) and $R_i = (D_p - D_b)/2$
(convex), and $h$ half the spall's angle (at the bearing centre for a race spall, at the
ball centre for a ball spall), intersecting the circles gives

- outer race: $h_\text{cap} = R_o\cos h - \sqrt{r_b^2 - R_o^2\sin^2 h} - (R_o - r_b)$,
  for small $h$ about $R_o^2 h^2 / (2 r_b) - R_o h^2 / 2$;
- inner race: $h_\text{cap} = (R_i + r_b) - R_i\cos h - \sqrt{r_b^2 - R_i^2\sin^2 h}$,
  about $R_i^2 h^2 / (2 r_b) + R_i h^2 / 2$;
- ball, facing the outer race:
  $h_\text{cap} = \sqrt{R_o^2 - r_b^2\sin^2 h} - r_b\cos h - (R_o - r_b)$,
  about $r_b h^2 (1 - r_b/R_o) / 2$;
- ball, facing the inner race:
  $h_\text{cap} = (R_i + r_b) - r_b\cos h - \sqrt{R_i^2 - r_b^2\sin^2 h}$,
  about $r_b h^2 (1 + r_b/R_i) / 2$

(the concave outer race curves towards the ball and lowers the cap; the convex inner race
curves away and raises it). A race spall wider than the ball ($R \sin h \ge r_b$) lets the
ball reach the bottom: the cap is then unbounded and the nominal depth applies.
`tests/dynamics/test_independent_reference.py` checks these against a numerical
intersection of the circles.
"""

import abc

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_finite, check_nonnegative, is_concrete, show
from ._geometry import BearingGeometry
from ._switches import Smoothing, angle_as, smooth_window


def _check_spall(width, depth):
    check_nonnegative("spall depth", depth)
    check_finite("spall width", width)
    if is_concrete(width):
        w = np.asarray(width)
        if np.any(w <= 0):
            raise ValueError(f"spall width must be > 0 rad, got {show(width)}")
        if np.any(w >= 2 * np.pi):
            raise ValueError(
                f"spall width {show(width)} rad is a full turn (2 pi rad) or more"
            )


def _radii(geometry):
    """(ball radius, outer-race radius, inner-race radius) at the contact, in m."""
    rb = geometry.ball_diameter / 2
    return rb, geometry.pitch_diameter / 2 + rb, geometry.pitch_diameter / 2 - rb


def _sqrt_or_zero(x):
    """sqrt(max(x, 0)) with a finite gradient (double where)."""
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def race_spall_cap(race_radius, ball_radius, half_angle, *, convex: bool):
    """Radial drop (m) of a ball centre into a race spall spanning `2 half_angle` (rad) at
    the bearing centre, on a race of `race_radius` (concave outer, convex inner). When the
    gap is wider than the ball (`race_radius sin h >= ball_radius`) the ball meets no
    edges and the drop is unbounded (`inf`)."""
    s = race_radius * jnp.sin(half_angle)
    c = race_radius * jnp.cos(half_angle)
    root = _sqrt_or_zero(ball_radius**2 - s**2)
    if convex:
        cap = (race_radius + ball_radius) - c - root
    else:
        cap = c - root - (race_radius - ball_radius)
    return jnp.where(s < ball_radius, cap, jnp.inf)


def ball_spall_cap(race_radius, ball_radius, half_angle, *, convex: bool):
    """Drop (m) of a ball towards a race when a spall spanning `2 half_angle` (rad) at the
    ball centre faces it (convex inner race, concave outer race)."""
    s = ball_radius * jnp.sin(half_angle)
    c = ball_radius * jnp.cos(half_angle)
    root = _sqrt_or_zero(race_radius**2 - s**2)
    if convex:
        return (race_radius + ball_radius) - c - root
    return root - c - (race_radius - ball_radius)


class SpallTrack(eqx.Module):
    """A fault's time-independent constants, computed once per simulation (`AbstractFault.
    track`): the reachable depths after the curvature cap and the edge scale. Its
    `depth_reduction` is what the vector field evaluates at every stage of every step.

    - `kind`: `"outer"` (the spall at `position`), `"inner"` (at the shaft angle +
      `position`) or `"ball"` (ball `ball`, at spin angle `spin_order` x shaft angle +
      `position`).
    - `depth`: reachable depth (m); for a ball, against the outer race, and `depth_inner`
      against the inner race.
    """

    kind: str = eqx.field(static=True)
    position: Float[Array, ""]
    half_width: Float[Array, ""]
    scale: Float[Array, ""]
    depth: Float[Array, ""]
    depth_inner: Float[Array, ""]
    spin_order: Float[Array, ""]
    ball: int = eqx.field(static=True)
    hard: bool = eqx.field(static=True)

    def depth_reduction(self, ball_angles, shaft_angle) -> Float[Array, " n"]:
        """Depth (m) removed from each ball's deflection at these angles (rad)."""
        def window(angle):
            return smooth_window(angle, self.half_width, self.scale, self.hard)

        if self.kind == "outer":
            return window(ball_angles - self.position) * self.depth
        if self.kind == "inner":
            ref = angle_as(shaft_angle + self.position, ball_angles.dtype)
            return window(ball_angles - ref) * self.depth
        spin = angle_as(self.spin_order * shaft_angle + self.position, ball_angles.dtype)
        facing = window(spin) * self.depth + window(spin + jnp.pi) * self.depth_inner
        one_hot = jnp.zeros_like(ball_angles).at[self.ball].set(1.0)
        return one_hot * facing


class AbstractFault(eqx.Module):
    """A localized defect. Concrete faults: `OuterRaceFault`, `InnerRaceFault`, `BallFault`."""

    width: eqx.AbstractVar[Float[ArrayLike, ""]]
    depth: eqx.AbstractVar[Float[ArrayLike, ""]]

    @abc.abstractmethod
    def track(self, geometry: BearingGeometry, smoothing: Smoothing) -> SpallTrack:
        """This fault's `SpallTrack` on `geometry` with `smoothing`."""

    def depth_reduction(
        self,
        ball_angles: Float[Array, " n"],
        shaft_angle: Float[Array, ""],
        geometry: BearingGeometry,
        smoothing: Smoothing,
    ) -> Float[Array, " n"]:
        """Depth (m) removed from each ball's deflection at these angles (rad)."""
        return self.track(geometry, smoothing).depth_reduction(ball_angles, shaft_angle)

    @abc.abstractmethod
    def effective_depth(self, geometry: BearingGeometry) -> Float[Array, ""]:
        """The depth a ball can reach in this spall (m)."""

    @property
    @abc.abstractmethod
    def kind(self) -> str:
        """`"outer"`, `"inner"` or `"ball"`."""


class OuterRaceFault(AbstractFault):
    """A spall fixed on the outer race, centred at `position` (rad; default $3\\pi/2$,
    the centre of the load zone, as CWRU's "@6:00" faults)."""

    width: Float[ArrayLike, ""]
    depth: Float[ArrayLike, ""]
    position: Float[ArrayLike, ""] = 1.5 * np.pi

    def __check_init__(self):
        _check_spall(self.width, self.depth)
        check_finite("spall position", self.position)

    @property
    def kind(self) -> str:
        return "outer"

    def effective_depth(self, geometry):
        rb, ro, _ = _radii(geometry)
        cap = race_spall_cap(ro, rb, self.width / 2, convex=False)
        return jnp.minimum(self.depth, cap)

    def track(self, geometry, smoothing):
        _, ro, _ = _radii(geometry)
        return _track("outer", self, smoothing.edge_scale(ro), self.effective_depth(geometry),
                      smoothing=smoothing)


class InnerRaceFault(AbstractFault):
    """A spall on the inner race, turning with the shaft: at angle
    `shaft_angle + position`. Its passage through the load zone modulates the impacts at
    the shaft frequency."""

    width: Float[ArrayLike, ""]
    depth: Float[ArrayLike, ""]
    position: Float[ArrayLike, ""] = 1.5 * np.pi

    def __check_init__(self):
        _check_spall(self.width, self.depth)
        check_finite("spall position", self.position)

    @property
    def kind(self) -> str:
        return "inner"

    def effective_depth(self, geometry):
        rb, _, ri = _radii(geometry)
        cap = race_spall_cap(ri, rb, self.width / 2, convex=True)
        return jnp.minimum(self.depth, cap)

    def track(self, geometry, smoothing):
        _, _, ri = _radii(geometry)
        return _track("inner", self, smoothing.edge_scale(ri), self.effective_depth(geometry),
                      smoothing=smoothing)


class BallFault(AbstractFault):
    """A spall on ball `ball` (static index), at body angle `position`.

    The ball spins at BSF relative to the cage, so the spall meets the outer race and the
    inner race once each per spin revolution: impacts at $2\\,$BSF, modulated at the cage
    frequency as the ball passes through the load zone. At spin angle
    $\\sigma = \\text{BSF order}\\,\\theta_s + \\text{position} \\equiv 0$ the spall faces
    the outer race, at $\\pi$ the inner race; each race has its own cap
    (`effective_depths`).
    """

    width: Float[ArrayLike, ""]
    depth: Float[ArrayLike, ""]
    position: Float[ArrayLike, ""] = 0.0
    ball: int = eqx.field(static=True, default=0)

    def __check_init__(self):
        _check_spall(self.width, self.depth)
        check_finite("spall position", self.position)
        if not isinstance(self.ball, int | np.integer) or self.ball < 0:
            raise ValueError(f"ball index must be a non-negative integer, got {self.ball!r}")

    @property
    def kind(self) -> str:
        return "ball"

    def effective_depths(self, geometry) -> tuple[Float[Array, ""], Float[Array, ""]]:
        """The depths (m) the spall reaches against the outer and the inner race."""
        rb, ro, ri = _radii(geometry)
        outer = ball_spall_cap(ro, rb, self.width / 2, convex=False)
        inner = ball_spall_cap(ri, rb, self.width / 2, convex=True)
        return jnp.minimum(self.depth, outer), jnp.minimum(self.depth, inner)

    def effective_depth(self, geometry):
        """The deeper of the two `effective_depths` (against the convex inner race)."""
        return jnp.maximum(*self.effective_depths(geometry))

    def track(self, geometry, smoothing):
        if self.ball >= geometry.n_balls:
            raise ValueError(f"ball index {self.ball} >= n_balls {geometry.n_balls}")
        outer, inner = self.effective_depths(geometry)
        return _track("ball", self, smoothing.edge_scale(geometry.ball_diameter / 2), outer,
                      inner, geometry.bsf_order, smoothing=smoothing)


def _track(kind, fault, scale, depth, depth_inner=0.0, spin_order=0.0, *, smoothing):
    def f(x):
        return jnp.asarray(x, dtype=float)

    return SpallTrack(kind, f(fault.position), f(fault.width) / 2, f(scale), f(depth),
                      f(depth_inner), f(spin_order), getattr(fault, "ball", 0),
                      smoothing.hard)
