r"""Simulated degradation: one vmapped batch of simulations of growing spall size.

The thesis's degradation run (`method.md` section 5): the same bearing simulated about 50
times with the spall growing from 0 to 3 mm, and time-domain features extracted from each
signal. Here the whole sweep is one `simulate_batch` over the spall (one compilation, one
integration with a column per severity), and each severity gets its own slip and noise
draw.

Spall sizes are lengths along the race (m), converted to the angle each fault type uses:
at the ball-centre radius $(D_p \pm D_b)/2$ for an outer/inner-race spall, and at the ball
centre ($D_b/2$) for a ball spall. The fault's curvature cap still applies: a ball cannot
drop deeper than the chord depth of the spall, so depth grows with length as the pit
opens even at a fixed nominal depth.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._custom_types import Key
from ..dynamics._faults import BallFault, InnerRaceFault, OuterRaceFault
from ..dynamics._geometry import BearingGeometry
from ..dynamics._model import BearingModel
from ..dynamics._operating import OperatingConditions
from ..dynamics._plausible import warn_implausible
from ..dynamics._simulate import (
    SimulationConfig,
    as_float_arrays,
    check_inputs,
    simulate_batch,
)
from ..signal._features import time_features


_KINDS = {"outer": OuterRaceFault, "inner": InnerRaceFault, "ball": BallFault}
MIN_LENGTH = 1e-9  # m: a "0 mm" spall (its depth is capped to ~3e-17 m, i.e. healthy)


def spall_angle(kind: str, length, geometry: BearingGeometry):
    """The angle (rad) a spall of `length` (m) spans, as the fault of `kind` defines it."""
    if kind == "outer":
        radius = (geometry.pitch_diameter + geometry.ball_diameter) / 2
    elif kind == "inner":
        radius = (geometry.pitch_diameter - geometry.ball_diameter) / 2
    elif kind == "ball":
        radius = geometry.ball_diameter / 2
    else:
        raise ValueError(f"fault kind must be one of {sorted(_KINDS)}, got {kind!r}")
    return jnp.maximum(length, MIN_LENGTH) / radius


def make_spall(kind: str, length, depth, geometry: BearingGeometry):
    """A fault of `kind` (`"outer"`, `"inner"`, `"ball"`) of `length` (m) and nominal
    `depth` (m), at the fault's default position."""
    width = spall_angle(kind, length, geometry)  # raises on an unknown kind
    return _KINDS[kind](width=width, depth=depth)


@dataclasses.dataclass(frozen=True)
class Degradation:
    """The result of `simulate_degradation`.

    - `length`, `depth`: the spall lengths and nominal depths (m), shape `(K,)`.
    - `effective_depth`: the depth a ball reaches (m), after the curvature cap.
    - `features`: name -> `(K,)` of `rms`, `kurtosis`, `skewness`, `crest_factor`,
      `peak_to_peak` of the acceleration in g.
    - `acceleration`: `(K, N)` signals in m/s^2 when kept, else None.
    - `ok`: `(K,)` whether each integration and its initial equilibrium succeeded.
    """

    kind: str
    length: np.ndarray
    depth: np.ndarray
    effective_depth: np.ndarray
    features: dict
    acceleration: np.ndarray | None
    ok: np.ndarray


def _check_sizes(length, depth):
    length = np.asarray(length, dtype=float)
    depth = np.broadcast_to(np.asarray(depth, dtype=float), length.shape).copy()
    if length.ndim != 1 or length.size < 2:
        raise ValueError(f"spall lengths must be a 1-D sequence of >= 2 sizes, got shape "
                         f"{length.shape}")
    for name, v in (("spall length", length), ("spall depth", depth)):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{name} contains NaN or inf")
        if np.any(v < 0):
            raise ValueError(f"{name} must be >= 0 m, got min {v.min():g}")
    return length, depth


def simulate_degradation(model: BearingModel, operating: OperatingConditions, length,
                         depth, *, kind: str = "outer", duration: float, fs: float,
                         key: Key, noise_std=0.0, config: SimulationConfig =
                         SimulationConfig(), keep_signals: bool = False,
                         mesh=None) -> Degradation:
    """Simulate `model` (its own faults replaced) with one spall of `kind` per entry of
    `length` (m) and `depth` (m, a scalar or one per length), all in one batch
    (`simulate_batch`).

    Each severity gets its own key (slip and sensor noise). Raises if a length exceeds the
    race (or ball) circumference; integration failures are reported in `ok`. `mesh`: a
    `jax.sharding.Mesh` to spread the severities over its devices (`simulate_batch`)."""
    if kind not in _KINDS:
        raise ValueError(f"fault kind must be one of {sorted(_KINDS)}, got {kind!r}")
    length, depth = _check_sizes(length, depth)
    geometry = model.geometry
    angle = np.asarray(spall_angle(kind, length, geometry))
    if np.any(angle >= 2 * np.pi):
        raise ValueError(f"spall length {length.max():g} m is longer than the "
                         f"{'ball' if kind == 'ball' else 'race'} circumference")
    # Validate one concrete instance (the batch is traced, so its checks are skipped):
    # the fault's sizes, and simulate's own checks and warnings on the concrete model (the
    # step against its stiffest mode, the sampling rate against its resonance), which
    # inside the batch would only come back as ok = False, or not at all.
    last = _KINDS[kind](width=float(angle[-1]), depth=float(depth[-1]))
    concrete = dataclasses.replace(model, faults=(last,))
    check_inputs(concrete, operating, float(duration), float(fs), config)
    warn_implausible(concrete, operating, float(fs), noise_std,
                     states_only=config.save_states)
    keys = jax.random.split(key, length.size)
    # Python numbers in the model (a sharpness, a load) traced, not static: one
    # compilation for all their values
    model, operating = as_float_arrays((model, operating))
    acc, feats, eff, ok = _sweep(model, operating, jnp.asarray(angle), jnp.asarray(depth),
                                 keys, jnp.asarray(noise_std, dtype=float), kind,
                                 float(duration), float(fs), config, mesh)
    return Degradation(kind, length, depth, np.asarray(eff),
                       {k: np.asarray(v) for k, v in feats.items()},
                       np.asarray(acc) if keep_signals else None, np.asarray(ok))


@eqx.filter_jit
def _sweep(model, operating, angle, depth, keys, noise_std, kind, duration, fs, config,
           mesh):
    """The batched sweep; compiled once per model structure, kind and signal length, so
    units differing in load, speed or parameters share one compilation."""

    def member(width, d):
        fault = _KINDS[kind](width=width, depth=d)
        return (dataclasses.replace(model, faults=(fault,)), operating,
                fault.effective_depth(model.geometry))

    # One simulate_batch: the severities are the columns of one ODE (faster than a
    # vmapped simulate on a CPU, the same records to rounding).
    models, operatings, effective = jax.vmap(member)(angle, depth)
    sig = simulate_batch(models, operatings, duration=duration, fs=fs, key=keys,
                         config=config, noise_std=noise_std, mesh=mesh)
    return (sig.acceleration, jax.vmap(time_features)(sig.acceleration_g), effective,
            sig.ok)
