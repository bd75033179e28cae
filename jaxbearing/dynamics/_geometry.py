"""Bearing geometry, kinematic fault frequencies and the Hertzian load-deflection constant."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_nonnegative, check_positive, check_range, is_concrete


def _speed(shaft_hz):
    """A shaft speed in Hz, checked >= 0 where concrete (a fault frequency is a rate)."""
    check_nonnegative("shaft speed (Hz)", shaft_hz)
    return shaft_hz


class BearingGeometry(eqx.Module):
    r"""Geometry of a deep-groove ball bearing.

    **Arguments:**

    - `n_balls`: number of rolling elements (static: it sets array shapes).
    - `ball_diameter`: ball diameter $D_b$ in m.
    - `pitch_diameter`: pitch diameter $D_p$ in m; must exceed `ball_diameter`.
    - `contact_angle`: contact angle $\alpha$ in rad, in $[0, \pi/2)$.
    - `inner_conformity`, `outer_conformity`: groove radius over ball diameter
      ($f = r_\text{groove} / D_b$, just above 0.5); only used by `hertz_constant`.
    - `name`: a label, used in metadata and plots.

    Kinematics (`method.md` section 1, the corrected formulas) with
    $r = (D_b / D_p) \cos\alpha$: FTF $= f_r (1 - r)/2$, BPFO $= n f_r (1 - r)/2$,
    BPFI $= n f_r (1 + r)/2$, BSF $= D_p/(2 D_b) f_r (1 - r^2)$.
    """

    n_balls: int = eqx.field(static=True)
    ball_diameter: Float[ArrayLike, ""]
    pitch_diameter: Float[ArrayLike, ""]
    contact_angle: Float[ArrayLike, ""] = 0.0
    inner_conformity: Float[ArrayLike, ""] = 0.52
    outer_conformity: Float[ArrayLike, ""] = 0.52
    name: str = eqx.field(static=True, default="custom")

    def __check_init__(self):
        if not isinstance(self.n_balls, int | np.integer) or self.n_balls < 3:
            raise ValueError(f"n_balls must be an integer >= 3, got {self.n_balls!r}")
        check_positive("ball_diameter", self.ball_diameter)
        check_positive("pitch_diameter", self.pitch_diameter)
        check_range("contact_angle", self.contact_angle, 0.0, np.pi / 2)
        check_range("inner_conformity", self.inner_conformity, 0.5, 1.0)
        check_range("outer_conformity", self.outer_conformity, 0.5, 1.0)
        if is_concrete(self.ball_diameter) and is_concrete(self.pitch_diameter):
            if np.any(np.asarray(self.ball_diameter) >= np.asarray(self.pitch_diameter)):
                raise ValueError(
                    f"ball_diameter (Db={self.ball_diameter!r}) must be smaller than "
                    f"pitch_diameter (Dp={self.pitch_diameter!r}): Db >= Dp is not a bearing"
                )

    @property
    def ratio(self) -> Float[Array, ""]:
        """$r = (D_b / D_p) \\cos\\alpha$."""
        return self.ball_diameter / self.pitch_diameter * jnp.cos(self.contact_angle)

    # Multipliers of the shaft frequency. Cage, ball-spin and race angles are these
    # multipliers times the shaft angle, which is why speed profiles stay exact.
    @property
    def cage_order(self) -> Float[Array, ""]:
        return (1.0 - self.ratio) / 2.0

    @property
    def bpfo_order(self) -> Float[Array, ""]:
        return self.n_balls * (1.0 - self.ratio) / 2.0

    @property
    def bpfi_order(self) -> Float[Array, ""]:
        return self.n_balls * (1.0 + self.ratio) / 2.0

    @property
    def bsf_order(self) -> Float[Array, ""]:
        return self.pitch_diameter / (2.0 * self.ball_diameter) * (1.0 - self.ratio**2)

    def ftf(self, shaft_hz):
        """Fundamental train (cage) frequency in Hz for shaft frequency `shaft_hz` (Hz)."""
        return self.cage_order * _speed(shaft_hz)

    def bpfo(self, shaft_hz):
        """Ball pass frequency, outer race, in Hz."""
        return self.bpfo_order * _speed(shaft_hz)

    def bpfi(self, shaft_hz):
        """Ball pass frequency, inner race, in Hz."""
        return self.bpfi_order * _speed(shaft_hz)

    def bsf(self, shaft_hz):
        """Ball spin frequency in Hz (a ball spall shows at `2 * bsf`)."""
        return self.bsf_order * _speed(shaft_hz)

    def fault_frequencies(self, shaft_hz) -> dict[str, Array]:
        """All characteristic frequencies (Hz) at shaft frequency `shaft_hz` (Hz)."""
        return {
            "fr": jnp.asarray(_speed(shaft_hz), dtype=float),
            "ftf": self.ftf(shaft_hz),
            "bpfo": self.bpfo(shaft_hz),
            "bpfi": self.bpfi(shaft_hz),
            "bsf": self.bsf(shaft_hz),
        }

    def hertz_constant(
        self, youngs_modulus: float = 2.08e11, poisson: float = 0.3
    ) -> Float[Array, ""]:
        r"""Load-deflection constant $k_b$ (N/m$^{1.5}$) of one ball between both races.

        Hertz point contact with the Hamrock & Brewe (1983) approximations of the
        ellipticity and elliptic integrals, for all-steel contacts, combined in series:
        $k_b = (k_i^{-2/3} + k_o^{-2/3})^{-3/2}$, so that $Q = k_b \delta^{3/2}$ with
        $\delta$ the total (inner + outer) deflection along the contact line.

        ??? cite "Reference"
            B. J. Hamrock, D. E. Brewe, "Simplified solution for stresses and deformations",
            J. Lubrication Technology 105 (1983) 171-177; T. A. Harris, M. N. Kotzalas,
            *Rolling Bearing Analysis*, 5th ed., ch. 6.
        """
        db = jnp.asarray(self.ball_diameter, dtype=float)
        dp = jnp.asarray(self.pitch_diameter, dtype=float)
        e_eff = youngs_modulus / (1.0 - poisson**2)
        race_i = (dp / jnp.cos(self.contact_angle) - db) / 2.0
        race_o = (dp / jnp.cos(self.contact_angle) + db) / 2.0
        rx_i = 1.0 / (2.0 / db + 1.0 / race_i)
        ry_i = 1.0 / (2.0 / db - 1.0 / (self.inner_conformity * db))
        rx_o = 1.0 / (2.0 / db - 1.0 / race_o)
        ry_o = 1.0 / (2.0 / db - 1.0 / (self.outer_conformity * db))

        def one_contact(rx, ry):
            r_eff = 1.0 / (1.0 / rx + 1.0 / ry)
            kappa = 1.0339 * (ry / rx) ** 0.636
            e_int = 1.0003 + 0.5968 * rx / ry
            f_int = 1.5277 + 0.6023 * jnp.log(ry / rx)
            return jnp.pi * kappa * e_eff * jnp.sqrt(2.0 * e_int * r_eff / 9.0) / f_int**1.5

        k_i, k_o = one_contact(rx_i, ry_i), one_contact(rx_o, ry_o)
        return (k_i ** (-2.0 / 3.0) + k_o ** (-2.0 / 3.0)) ** (-1.5)
