r"""Physical parameters of the 5-DOF model, their defaults and search ranges.

The thesis's Table 3.2 (`method.md` section 2) is not self-consistent: with its values the
resonator sits at $\sqrt{k_r/m_r}/2\pi = 11.4$ kHz, the pedestal mode is overdamped,
$c_r = 5.4\times10^7$ lies outside its own range, and $k_b = 6.9\times10^{11}$ is about 70
times stiffer than Hertz theory gives for a 6205. The project's defaults keep the thesis's
masses and shaft values and derive the rest from the stated targets:

| symbol | default | source |
|---|---|---|
| `ms` | 0.5134 kg | thesis Table 3.2 |
| `mp` | 1.752 kg | thesis Table 3.2 |
| `mr` | 0.8392 kg | thesis Table 3.2 |
| `ks` | 9.2325e7 N/m | thesis Table 3.2 |
| `kp` | 3.0973e6 N/m | with `kr`: the pedestal-resonator pair's modes at 174 Hz and 15 kHz |
| `kr` | 5.0398e9 N/m | idem (solved together; `tests/test_model.py` checks the modes) |
| `kb` | 9.41e9 N/m^1.5 (6205) | Hertz theory, `BearingGeometry.hertz_constant` (steel, f = 0.52) |
| `cs` | 4917 N s/m | thesis Table 3.2 (36 % of critical for the shaft) |
| `cp` | 2000 N s/m | lower end of the thesis's range (35 % of critical at 174 Hz) |
| `cr` | 6504 N s/m | $0.05 \cdot 2\sqrt{k_r m_r}$ (in the thesis's range); the coupled 15 kHz |
|  |  | mode's damping ratio is 6.3 %, as its modal mass is not $m_r$ |
| `c` | 8.1927e-7 m | thesis Table 3.2 (radial clearance) |
| `slip` | 0.0198 | thesis Table 3.2 (1-2 % per Sawalhi & Randall) |
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import ArrayLike, Float

from .._checks import check_nonnegative, check_positive, check_range
from ._geometry import BearingGeometry


PARAMETER_NAMES = ("ms", "mp", "mr", "ks", "kp", "kr", "kb", "cs", "cp", "cr", "c", "slip")

PARAMETER_UNITS = {
    "ms": "kg", "mp": "kg", "mr": "kg", "ks": "N/m", "kp": "N/m", "kr": "N/m",
    "kb": "N/m^1.5", "cs": "N s/m", "cp": "N s/m", "cr": "N s/m", "c": "m", "slip": "1",
}

# Search ranges for identification: the thesis's Table 3.2, except `kb`, whose thesis range
# (1e11-1e12) excludes the Hertzian value of every bearing in `BEARINGS` (0.5e10-1e10).
SEARCH_RANGES: dict[str, tuple[float, float]] = {
    "ms": (0.01, 2.0), "mp": (0.01, 2.0), "mr": (0.01, 2.0),
    "ks": (1e6, 1e8), "kp": (1e6, 1e8), "kr": (1e8, 1e10), "kb": (1e9, 1e12),
    "cs": (2e3, 1e4), "cp": (2e3, 1e4), "cr": (2e3, 1e4),
    "c": (1e-7, 1e-5), "slip": (0.008, 0.02),
}


class ModelParameters(eqx.Module):
    """The twelve physical parameters of the 5-DOF model, in SI units.

    Every field is an array (scalar, or with a leading batch axis under `jax.vmap`), so one
    compiled simulation serves a whole batch. Construction rejects NaN, non-positive
    masses and stiffnesses, negative damping or clearance and slip outside [0, 0.1],
    naming the field. Names follow `method.md`: masses `ms, mp, mr` (shaft, pedestal,
    resonator), stiffnesses `ks, kp, kr`, load-deflection factor `kb`, dampings
    `cs, cp, cr`, radial clearance `c`, slip fraction `slip`.
    """

    ms: Float[ArrayLike, "*batch"] = 0.5134
    mp: Float[ArrayLike, "*batch"] = 1.752
    mr: Float[ArrayLike, "*batch"] = 0.8392
    ks: Float[ArrayLike, "*batch"] = 9.2325e7
    kp: Float[ArrayLike, "*batch"] = 3.0973e6
    kr: Float[ArrayLike, "*batch"] = 5.0398e9
    kb: Float[ArrayLike, "*batch"] = 9.41e9
    cs: Float[ArrayLike, "*batch"] = 4917.0
    cp: Float[ArrayLike, "*batch"] = 2000.0
    cr: Float[ArrayLike, "*batch"] = 6504.0
    c: Float[ArrayLike, "*batch"] = 8.1927e-7
    slip: Float[ArrayLike, "*batch"] = 0.0198

    def __check_init__(self):
        for name in ("ms", "mp", "mr", "ks", "kp", "kr", "kb"):
            check_positive(name, getattr(self, name))
        for name in ("cs", "cp", "cr", "c"):
            check_nonnegative(name, getattr(self, name))
        check_range("slip", self.slip, 0.0, 0.1, closed_hi=True)

    @classmethod
    def for_bearing(cls, geometry: BearingGeometry, **overrides) -> "ModelParameters":
        """Defaults with `kb` from Hertz theory for `geometry`, then `overrides` by name."""
        with jax.ensure_compile_time_eval():  # a constant, even inside a jitted caller
            kb = geometry.hertz_constant()
        values = {"kb": kb} | overrides
        return cls.from_dict(values)

    @classmethod
    def from_dict(cls, values: dict, base: "ModelParameters | None" = None):
        """Parameters from a mapping of symbol -> SI value; unknown keys are an error."""
        unknown = sorted(set(values) - set(PARAMETER_NAMES))
        if unknown:
            raise ValueError(
                f"unknown parameter name(s) {unknown}; known: {', '.join(PARAMETER_NAMES)}"
            )
        base = cls() if base is None else base
        fields = {k: getattr(base, k) for k in PARAMETER_NAMES}
        for k, v in values.items():
            if isinstance(v, bool) or not isinstance(v, int | float | ArrayLike):
                raise ValueError(f"parameter {k} must be a number, got {v!r}")
            fields[k] = v
        return cls(**fields)

    def with_resonance(self, f_hz: float, damping_ratio: float = 0.05) -> "ModelParameters":
        r"""The same parameters with `kr` (and `cr`) set so that the pedestal-resonator
        pair's upper mode is at `f_hz` with `damping_ratio` of critical damping.

        From $\det(K - \omega^2 M) = 0$ for the pair:
        $k_r = \omega^2 m_r (k_p - \omega^2 m_p) / (k_p - \omega^2 (m_p + m_r))$.
        """
        w2 = (2 * np.pi * f_hz) ** 2
        mp, mr, kp = float(self.mp), float(self.mr), float(self.kp)
        if not w2 * (mp + mr) > kp:
            raise ValueError(f"resonance {f_hz:g} Hz is below the pedestal mode")
        kr = w2 * mr * (kp - w2 * mp) / (kp - w2 * (mp + mr))
        cr = 2 * damping_ratio * np.sqrt(kr * mr)
        return dataclasses.replace(self, kr=kr, cr=cr)

    def to_dict(self) -> dict[str, float]:
        """Plain floats by symbol (for JSON); only for unbatched parameters."""
        return {k: float(getattr(self, k)) for k in PARAMETER_NAMES}

    def as_arrays(self) -> "ModelParameters":
        """The same parameters with every field a float64 JAX array."""
        return dataclasses.replace(
            self, **{k: jnp.asarray(getattr(self, k), dtype=float) for k in PARAMETER_NAMES}
        )
