r"""The physics-linked health indicator: RMS observed through the simulated bearing.

The thesis treats the RMS as if it were the crack size in the Paris law. Here the Paris law
grows the spall size $a$, and the degradation simulation (`simulate_degradation`) says
which RMS a spall of size $a$ produces: $g(a)$, a `MonotoneInterpolant` of simulated RMS
against spall length on its rising branch. A measured, healthy-normalised indicator is
the fault's contribution on top of a healthy background (powers add for independent
sources):

$$h(a) = \sqrt{b^2 + (\gamma\, g(a))^2},$$

with background $b$ (1 for an indicator normalised by its healthy level) and transfer
gain $\gamma$ from the simulated resonator to the real sensor, which the model cannot
know: `calibrated` sets it from the level the indicator reaches at failure (e.g. from
run-to-failure learning records). The failure size is the thesis's threshold: the spall
size beyond which growing severity no longer raises the simulated RMS.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ._degradation import Degradation
from ._monotone import MonotoneInterpolant


class PhysicsLinkedIndicator(eqx.Module):
    """$h(a) = \\sqrt{b^2 + (\\gamma g(a))^2}$ (see the module docstring).

    - `curve`: $g$, simulated indicator against spall size (m).
    - `gain`: $\\gamma$; `background`: $b$.
    - `failure_size`: the spall size (m) at the end of the rising branch of $g$.
    """

    curve: MonotoneInterpolant
    gain: Float[ArrayLike, ""] = 1.0
    background: Float[ArrayLike, ""] = 1.0

    @classmethod
    def from_degradation(cls, degradation: Degradation, feature: str = "rms", *,
                         gain: float = 1.0, background: float = 1.0
                         ) -> "PhysicsLinkedIndicator":
        """Fit $g$ to `degradation.features[feature]` against `degradation.length`, up
        to its peak."""
        if feature not in degradation.features:
            raise ValueError(f"no feature {feature!r}; have {sorted(degradation.features)}")
        if not np.all(degradation.ok):
            bad = np.flatnonzero(~np.asarray(degradation.ok)).tolist()
            raise ValueError(f"degradation simulations {bad} failed: refusing to fit them")
        curve = MonotoneInterpolant.fit(degradation.length, degradation.features[feature],
                                        until_peak=True)
        return cls(curve, gain, background)

    @property
    def failure_size(self) -> float:
        return float(self.curve.x[-1])

    def __call__(self, a: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
        """$h(a)$. Below the first knot $g$ is held; past the failure size it goes on
        linearly with the branch's mean slope $g(a_f)/a_f$ (the simulated single spall
        saturates, real damage keeps spreading), so that an indicator above the level at
        failure is explained by a spall past the failure size, not by noise."""
        x, y = self.curve.x, self.curve.y
        a = jnp.asarray(a, dtype=float)
        inside = self.curve(jnp.clip(a, x[0], x[-1]))
        beyond = y[-1] + (y[-1] / x[-1]) * (a - x[-1])
        fault = self.gain * jnp.where(a > x[-1], beyond, inside)
        return jnp.sqrt(self.background**2 + fault**2)

    def calibrated(self, level_at_failure: float) -> "PhysicsLinkedIndicator":
        """The same indicator with the gain that makes $h$(`failure_size`) equal
        `level_at_failure` (which must exceed the background)."""
        b = float(self.background)
        if not np.isfinite(level_at_failure) or level_at_failure <= b:
            raise ValueError(f"level at failure {level_at_failure!r} must exceed the "
                             f"background {b:g}")
        g_fail = float(self.curve(self.failure_size))
        gain = np.sqrt(level_at_failure**2 - b**2) / g_fail
        return PhysicsLinkedIndicator(self.curve, gain, self.background)

    def with_background(self, background) -> "PhysicsLinkedIndicator":
        """The same map on another healthy level $b$ (traceable: NUTS may infer it). The
        gain is kept, so the fault's contribution is unchanged."""
        return PhysicsLinkedIndicator(self.curve, self.gain, background)

    def size_at(self, level) -> Float[Array, "..."]:
        """The spall size whose indicator is `level` (inverse of $h$ on the branch)."""
        level = np.asarray(level, dtype=float)
        b, gain = float(self.background), float(self.gain)
        if np.any(level < b):
            raise ValueError(f"level {level!r} below the background {b:g}")
        return self.curve.inverse(np.sqrt(level**2 - b**2) / gain)
