r"""Operating conditions: shaft speed and radial load, constant or varying in time.

A profile is piecewise linear in time between knots and constant outside them. That one
form covers a constant value (one knot), a ramp (two), steps (steep segments) and sampled
tacho or load records (many). The shaft angle is its exact integral, piecewise quadratic,
so a speed change introduces no integration error in the ball and cage angles: every
angle in the model is a fixed multiple of the shaft angle.

A profile's knots are one-dimensional. A batch of profiles is evaluated inside
`jax.vmap` (each member sees its own knots), or laid out batch-last by `simulate_batch`
(`PiecewiseLinear.columns`: knots on axis 0, one column per member, one time for all);
a profile with a leading batch axis evaluated outside `vmap` is refused.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_finite, check_nonnegative, check_positive, is_concrete


SPEED = "shaft speed (Hz)"
LOAD = "radial load (N)"


def take_columns(a, k):
    """`a[k]` along axis 0, column by column: `k` has `a`'s trailing shape (batch-last
    layout); for one-dimensional `a`, plain indexing."""
    if a.ndim == 1:
        return a[k]
    k = jnp.broadcast_to(k, a.shape[1:])
    return jnp.take_along_axis(a, k[None], axis=0)[0]


def _interp_columns(t, tk, vk):
    """`jnp.interp(t, tk[:, j], vk[:, j])` for every column `j` at once (constant outside
    the knots; strictly increasing knots, as `PiecewiseLinear` checks; a repeated knot
    time gives the later value, not NaN)."""
    k = jnp.clip(jnp.sum(tk <= t, axis=0) - 1, 0, tk.shape[0] - 2)
    t0, t1 = take_columns(tk, k), take_columns(tk, k + 1)
    v0, v1 = take_columns(vk, k), take_columns(vk, k + 1)
    span = t1 - t0
    safe = jnp.where(span > 0, span, 1.0)  # double where: no NaN value or gradient
    w = jnp.where(span > 0, jnp.clip((t - t0) / safe, 0.0, 1.0), (t >= t1) * 1.0)
    return v0 + w * (v1 - v0)


class PiecewiseLinear(eqx.Module):
    """A scalar function of time, linear between knots `(times[k], values[k])`.

    **Arguments:**

    - `times`: knot times in s, strictly increasing, shape `(K,)`.
    - `values`: values at the knots, shape `(K,)`.
    """

    times: Float[Array, " knots"]
    values: Float[Array, " knots"]
    name: str = eqx.field(static=True)
    batch_last: bool = eqx.field(static=True, default=False)

    def __init__(
        self,
        times: Float[ArrayLike, " knots"],
        values: Float[ArrayLike, " knots"],
        name: str = "profile",
    ):
        self.times = jnp.atleast_1d(jnp.asarray(times, dtype=float))
        self.values = jnp.atleast_1d(jnp.asarray(values, dtype=float))
        self.name = name
        if self.times.ndim != 1 or self.values.ndim != 1:
            raise ValueError(
                f"{name}: times and values must be one-dimensional (knots,), got shapes "
                f"{self.times.shape} and {self.values.shape} (build a batch of profiles "
                "with jax.vmap)")
        if self.times.shape[-1:] != self.values.shape[-1:]:
            raise ValueError(
                f"{name}: times and values differ in length: {self.times.shape} vs "
                f"{self.values.shape}"
            )
        check_finite(f"{name} times", self.times)
        check_finite(f"{name} values", self.values)
        if is_concrete(self.times) and np.any(np.diff(np.asarray(self.times)) <= 0):
            raise ValueError(f"{name} times must be strictly increasing")

    @classmethod
    def columns(cls, times, values, name: str = "profile") -> "PiecewiseLinear":
        """A batch of profiles laid out batch-last, knots on axis 0 and one column per
        member, `(knots, batch)` (how `simulate_batch` integrates them; the knots were
        checked when each member's profile was built)."""
        profile = object.__new__(cls)
        for field, value in (("times", times), ("values", values), ("name", name),
                             ("batch_last", True)):
            object.__setattr__(profile, field, value)
        return profile

    def _check_layout(self):
        if self.times.ndim > 1 and not self.batch_last:
            raise ValueError(
                f"{self.name}: a profile with a batch axis (times {self.times.shape}) is "
                "evaluated inside jax.vmap, member by member (or by simulate_batch)")

    def __call__(self, t: Float[ArrayLike, ""]) -> Float[Array, ""]:
        """The value at time `t`."""
        self._check_layout()
        if self.times.shape[0] == 1:  # constant: no interpolation in the vector field
            return self.values[0] + jnp.zeros_like(t, dtype=self.values.dtype)
        if self.batch_last:
            return _interp_columns(t, self.times, self.values)
        return jnp.interp(t, self.times, self.values)

    def integral(self, t: Float[ArrayLike, ""]) -> Float[Array, ""]:
        """Exact integral of the profile from 0 to `t` (constant extension outside knots)."""
        self._check_layout()
        tk, vk = self.times, self.values
        if tk.shape[0] == 1:  # constant
            return vk[0] * t
        # Integral from tk[0] to each knot (trapezoids are exact for linear segments).
        cumulative = jnp.concatenate(
            [jnp.zeros_like(vk[:1]),
             jnp.cumsum(0.5 * (vk[1:] + vk[:-1]) * jnp.diff(tk, axis=0), axis=0)]
        )

        def from_first_knot(s):
            s_in = jnp.clip(s, tk[0], tk[-1])
            if self.batch_last:
                k = jnp.clip(jnp.sum(tk <= s_in, axis=0) - 1, 0, tk.shape[0] - 1)
                v_s = _interp_columns(s_in, tk, vk)
            else:
                k = jnp.clip(jnp.searchsorted(tk, s_in, side="right") - 1, 0,
                             tk.shape[0] - 1)
                v_s = jnp.interp(s_in, tk, vk)
            tau = s_in - take_columns(tk, k)
            inside = take_columns(cumulative, k) + 0.5 * (take_columns(vk, k) + v_s) * tau
            below = jnp.minimum(s - tk[0], 0.0) * vk[0]
            above = jnp.maximum(s - tk[-1], 0.0) * vk[-1]
            return inside + below + above

        return from_first_knot(t) - from_first_knot(jnp.zeros_like(t))

    def average(self, t: Float[ArrayLike, ""], window: float) -> Float[Array, ""]:
        """Mean of the profile over the centred window `[t - window/2, t + window/2]` (s),
        exact (from `integral`); equal to the value itself on a constant or linear
        stretch."""
        self._check_layout()
        if self.times.shape[0] == 1:
            return self.values[0]
        half = 0.5 * window
        return (self.integral(t + half) - self.integral(t - half)) / window

    def bounds(self) -> tuple[float, float]:
        """(min, max) of the profile over all time (concrete profiles only)."""
        v = np.asarray(self.values)
        return float(v.min()), float(v.max())


class OperatingConditions(eqx.Module):
    """Shaft speed (Hz) and radial load (N) as functions of time.

    The load acts on the shaft in $-y$ (6 o'clock), so the load zone is centred at
    $\\phi = 3\\pi/2$. Build with `constant`, `ramp` or `sampled`, or directly from two
    `PiecewiseLinear` profiles.
    """

    speed_hz: PiecewiseLinear
    load_n: PiecewiseLinear

    def __check_init__(self):
        check_nonnegative(SPEED, self.speed_hz.values)
        check_nonnegative(LOAD, self.load_n.values)

    def shaft_angle(self, t: Float[ArrayLike, ""]) -> Float[Array, ""]:
        """Shaft angle in rad at time `t`: $2\\pi \\int_0^t f_r\\,dt$, exact."""
        return 2.0 * jnp.pi * self.speed_hz.integral(t)

    @classmethod
    def constant(cls, speed_hz: float, load_n: float = 1000.0) -> "OperatingConditions":
        """Constant shaft speed `speed_hz` (Hz) and load `load_n` (N); a speed of 0 is a
        bearing at rest (statics)."""
        return cls(PiecewiseLinear(0.0, speed_hz, SPEED), PiecewiseLinear(0.0, load_n, LOAD))

    @classmethod
    def ramp(
        cls, f0: float, f1: float, t0: float, t1: float, load_n: float = 1000.0
    ) -> "OperatingConditions":
        """Speed rising (or falling) linearly from `f0` to `f1` Hz between `t0` and `t1` s."""
        return cls(
            PiecewiseLinear([t0, t1], [f0, f1], SPEED), PiecewiseLinear(0.0, load_n, LOAD)
        )

    @classmethod
    def sampled(
        cls, times, speed_hz, load_times=None, load_n=1000.0
    ) -> "OperatingConditions":
        """Sampled profiles (e.g. a tacho record), interpolated linearly."""
        load_times = 0.0 if load_times is None else load_times
        return cls(
            PiecewiseLinear(times, speed_hz, SPEED), PiecewiseLinear(load_times, load_n, LOAD)
        )

    @classmethod
    def from_rpm(cls, rpm: float, load_n: float = 1000.0) -> "OperatingConditions":
        """Constant speed given in revolutions per minute, > 0 (a machine that runs; for a
        bearing at rest, as in statics, use `constant(0.0, load_n)`)."""
        check_positive("shaft speed (rpm)", rpm)
        return cls.constant(rpm / 60.0, load_n)
