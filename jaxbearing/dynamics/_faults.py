r"""Localized spalls on the outer race, the inner race and one ball.

Each fault returns, for every ball, the depth $\beta_j C_d$ by which it reduces that
ball's contact deflection (`method.md` section 2). Widths are angles: for the races, the
angle the spall spans at the bearing centre (ball-centre angle); for a ball, the angle it
spans at the ball centre. A ball cannot drop deeper into a spall than its curvature allows:
the effective depth is $\min(C_d, \rho - \sqrt{\rho^2 - (L/2)^2})$ with $L$ the spall
length, $\rho = D_b/2$ for race spalls, and $\rho$ the inner-race radius for a ball spall
(the race surface that dips into the pit).
"""

import abc

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_finite, check_nonnegative, is_concrete
from ._geometry import BearingGeometry
from ._switches import Smoothing


def _check_spall(width, depth):
    check_nonnegative("spall depth", depth)
    check_finite("spall width", width)
    if is_concrete(width):
        w = np.asarray(width)
        if np.any(w <= 0):
            raise ValueError(f"spall width must be > 0 rad, got {width!r}")
        if np.any(w >= 2 * np.pi):
            raise ValueError(
                f"spall width {width!r} rad is wider than the race (2 pi rad = a full turn)"
            )


def _chord_depth(radius, length):
    half = jnp.minimum(length / 2, radius)
    return radius - jnp.sqrt(radius**2 - half**2)


class AbstractFault(eqx.Module):
    """A localized defect. Concrete faults: `OuterRaceFault`, `InnerRaceFault`, `BallFault`."""

    width: eqx.AbstractVar[Float[ArrayLike, ""]]
    depth: eqx.AbstractVar[Float[ArrayLike, ""]]

    @abc.abstractmethod
    def depth_reduction(
        self,
        ball_angles: Float[Array, " n"],
        shaft_angle: Float[Array, ""],
        geometry: BearingGeometry,
        smoothing: Smoothing,
    ) -> Float[Array, " n"]:
        """Depth (m) removed from each ball's deflection at these angles (rad)."""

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
        race_radius = (geometry.pitch_diameter + geometry.ball_diameter) / 2
        cap = _chord_depth(geometry.ball_diameter / 2, self.width * race_radius)
        return jnp.minimum(self.depth, cap)

    def depth_reduction(self, ball_angles, shaft_angle, geometry, smoothing):
        over = smoothing.window(ball_angles - self.position, self.width)
        return over * self.effective_depth(geometry)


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
        race_radius = (geometry.pitch_diameter - geometry.ball_diameter) / 2
        cap = _chord_depth(geometry.ball_diameter / 2, self.width * race_radius)
        return jnp.minimum(self.depth, cap)

    def depth_reduction(self, ball_angles, shaft_angle, geometry, smoothing):
        over = smoothing.window(ball_angles - shaft_angle - self.position, self.width)
        return over * self.effective_depth(geometry)


class BallFault(AbstractFault):
    """A spall on ball `ball` (static index), at body angle `position`.

    The ball spins at BSF relative to the cage, so the spall meets the outer race and the
    inner race once each per spin revolution: impacts at $2\\,$BSF, modulated at the cage
    frequency as the ball passes through the load zone.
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

    def effective_depth(self, geometry):
        race_radius = (geometry.pitch_diameter - geometry.ball_diameter) / 2
        cap = _chord_depth(race_radius, self.width * geometry.ball_diameter / 2)
        return jnp.minimum(self.depth, cap)

    def depth_reduction(self, ball_angles, shaft_angle, geometry, smoothing):
        if self.ball >= geometry.n_balls:
            raise ValueError(f"ball index {self.ball} >= n_balls {geometry.n_balls}")
        spin = geometry.bsf_order * shaft_angle + self.position
        facing = smoothing.window(spin, self.width) + smoothing.window(spin + jnp.pi, self.width)
        one_hot = jnp.zeros(ball_angles.shape).at[self.ball].set(1.0)
        return one_hot * facing * self.effective_depth(geometry)
