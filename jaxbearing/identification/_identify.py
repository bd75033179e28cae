"""Identification of model parameters from a measured signal: particle swarm, then
gradient refinement (optax Adam) through the diffrax simulation.

The refinement is a short `lax.scan` over optax rather than `optimistix.minimise`:
optimistix returns the last iterate, while a fixed budget of Adam steps on a rough loss
must return the best one seen, and must step over a failed simulation's NaN gradient."""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._checks import check_band, check_finite, check_key, check_positive
from .._custom_types import Key
from ..dynamics._model import BearingModel
from ..dynamics._operating import OperatingConditions
from ..dynamics._parameters import PARAMETER_NAMES
from ..dynamics._signal import G
from ..dynamics._simulate import SimulationConfig, as_float_arrays, simulate
from ._loss import FeatureTarget, feature_loss, spectral_loss
from ._pso import PENALTY, ParticleSwarm, run_pso


FAULT_FIELDS = ("depth", "width")
# Default free parameters and search ranges: the resonator (frequency and damping), the
# Hertzian contact constant, the clearance (load-zone width) and the spall depth. Masses
# stay fixed: frequencies fix only k/m ratios (see `experiments/identify_cwru.py`). The
# damping range reaches below the thesis's 2e3 so that 5 % damping of a 2-5 kHz resonance
# (where CWRU's impacts ring) is inside it.
DEFAULT_FREE = {
    "kr": (1e8, 1e10), "cr": (5e2, 1e4), "kb": (3e9, 3e10), "c": (1e-7, 1e-5),
    "depth": (2e-7, 2e-5),
}
LOG_SCALE = {"kr", "kb", "c", "depth", "ks", "kp", "cs", "cp", "cr"}


class IdentificationProblem(eqx.Module):
    """Which parameters to fit, in which ranges, against which measured target.

    - `model`: the template `BearingModel` (geometry, fixed parameters, one fault or none).
    - `operating`: the measured record's operating conditions.
    - `names`: free parameters: symbols of `PARAMETER_NAMES`, or `depth`/`width` of the
      first fault.
    - `lower`, `upper`: their bounds (SI); `log_scale`: per name, search in log10.
    - `target`: `FeatureTarget` of the measured signal.
    - `duration`, `config`: each simulation (static); `key`: fixed, so that every particle
      sees the same slip (common random numbers: a deterministic objective).
    """

    model: BearingModel
    operating: OperatingConditions
    names: tuple = eqx.field(static=True)
    lower: tuple = eqx.field(static=True, converter=lambda v: tuple(map(float, v)))
    upper: tuple = eqx.field(static=True, converter=lambda v: tuple(map(float, v)))
    log_scale: tuple = eqx.field(static=True, converter=lambda v: tuple(map(bool, v)))
    target: FeatureTarget
    duration: float = eqx.field(static=True)
    config: SimulationConfig = eqx.field(static=True)
    key: Key

    def __check_init__(self):
        for name in self.names:
            if name not in PARAMETER_NAMES and name not in FAULT_FIELDS:
                raise ValueError(f"cannot identify {name!r}: not a parameter or fault field")
            if name in FAULT_FIELDS and not self.model.faults:
                raise ValueError(f"cannot identify {name!r}: the model has no fault")
        if not len(self.names) == len(self.lower) == len(self.upper) == len(self.log_scale):
            raise ValueError("names, lower, upper and log_scale differ in length")

    def model_at(self, x) -> BearingModel:
        """The template with the free parameters set to `x` (SI units)."""
        params = {n: x[i] for i, n in enumerate(self.names) if n in PARAMETER_NAMES}
        fault = {n: x[i] for i, n in enumerate(self.names) if n in FAULT_FIELDS}
        model = dataclasses.replace(
            self.model, params=dataclasses.replace(self.model.params, **params))
        if fault:
            first = dataclasses.replace(model.faults[0], **fault)
            model = dataclasses.replace(model, faults=(first, *model.faults[1:]))
        return model

    def unit_box(self):
        """Maps between the search box and the unit cube (log10 where `log_scale`):
        `(to_x, to_z)` with `to_x(z)` clipping `z` into [0, 1]."""
        log = np.asarray(self.log_scale)
        lo = np.where(log, np.log10(np.where(log, self.lower, 1.0)), self.lower)
        hi = np.where(log, np.log10(np.where(log, self.upper, 1.0)), self.upper)
        lo_j, span, log_j = jnp.asarray(lo), jnp.asarray(hi - lo), jnp.asarray(log)

        def to_x(z):
            u = lo_j + span * jnp.clip(z, 0.0, 1.0)
            return jnp.where(log_j, 10.0**u, u)

        def to_z(x):
            x = jnp.asarray(x, dtype=float)
            u = jnp.where(log_j, jnp.log10(jnp.where(log_j, x, 1.0)), x)
            return (u - lo_j) / span

        return to_x, to_z

    def simulate_at(self, x):
        return simulate(self.model_at(x), self.operating, duration=self.duration,
                        fs=self.target.fs, key=self.key, config=self.config)

    def _loss(self, x, which):
        sig = self.simulate_at(x)
        value = which(sig.acceleration / G, self.target)
        return jnp.where(sig.ok & jnp.isfinite(value), value, PENALTY)

    def swarm_loss(self, x):
        """The thesis's feature-matching loss at `x` (penalty when the simulation fails)."""
        return self._loss(x, feature_loss)

    def refine_loss(self, x):
        """The smooth spectral loss at `x`, for gradients."""
        return self._loss(x, spectral_loss)


def make_problem(model: BearingModel, operating: OperatingConditions, measured, fs: float,
                 *, band, target_hz: float, names=None, bounds=None, duration=0.2,
                 dt_max=4e-6, key: Key, nperseg=1024) -> IdentificationProblem:
    """An `IdentificationProblem` with the default free parameters (`DEFAULT_FREE`) unless
    `names`/`bounds` ({name: (lo, hi)}) say otherwise. `measured` is in g."""
    check_key("key", key)
    check_positive("fs", fs)
    check_positive("duration", duration)
    check_positive("dt_max", dt_max)
    band = check_band("band", band, float(fs))
    check_positive("target_hz", target_hz)
    if target_hz >= fs / 2:
        raise ValueError(f"target_hz = {target_hz:g} Hz is above the Nyquist frequency "
                         f"{fs / 2:g} Hz")
    if duration * fs < nperseg:
        raise ValueError(f"duration {duration:g} s is {duration * fs:.0f} samples at {fs:g} Hz; "
                         f"the simulated record needs at least nperseg = {nperseg}")
    measured = np.asarray(measured, dtype=float)
    if measured.ndim != 1 or measured.size < nperseg:
        raise ValueError(f"measured must be 1-D with at least nperseg = {nperseg} samples, "
                         f"got shape {measured.shape}")
    check_finite("measured signal", measured)
    names = tuple(names or DEFAULT_FREE)
    bounds = {**DEFAULT_FREE, **(bounds or {})}
    missing = [n for n in names if n not in bounds]
    if missing:
        raise ValueError(f"no bounds for {missing}")
    target = FeatureTarget.from_signal(measured, fs, band, target_hz, nperseg=nperseg)
    return IdentificationProblem(
        as_float_arrays(model), as_float_arrays(operating), names,
        [bounds[n][0] for n in names], [bounds[n][1] for n in names],
        [n in LOG_SCALE for n in names], target, float(duration),
        SimulationConfig(dt_max=dt_max), key)


@dataclasses.dataclass(frozen=True)
class IdentificationResult:
    """`parameters` (free parameters by name, SI), `loss_swarm` / `loss_refined` (the
    refinement loss at the swarm's best and after refinement), `feature_loss_swarm` /
    `feature_loss_refined` (the thesis's loss at both), `simulations` (forward
    simulations: swarm evaluations plus one per refinement step, each with its gradient),
    `history_best`, `history_mean` (swarm), `refine_steps` taken."""

    parameters: dict
    swarm_parameters: dict
    loss_swarm: float
    loss_refined: float
    feature_loss_swarm: float
    feature_loss_refined: float
    simulations: int
    refine_steps: int
    history_best: np.ndarray
    history_mean: np.ndarray


@eqx.filter_jit
def _losses(problem, x):
    return problem.refine_loss(x), problem.swarm_loss(x)


def refine(problem: IdentificationProblem, x0, *, steps: int = 10,
           learning_rate: float = 0.01):
    """Gradient descent (optax Adam) on `refine_loss` from `x0`, in the unit box of the
    search space (log10 where asked): `learning_rate` is a fraction of each range.

    Every step evaluates the loss and its gradient once (one simulation through diffrax);
    the best point seen is returned, so the result is never worse than `x0`. A non-finite
    gradient (a failed simulation) is zeroed (`optax.zero_nans`) and Adam carries on from
    its momentum; a non-finite loss never counts as best.

    **Returns:** `(x, loss, steps_taken)`.
    """
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 0:
        raise ValueError(f"refine steps must be a non-negative integer, got {steps!r}")
    to_x, to_z = problem.unit_box()
    x0 = jnp.asarray(x0, dtype=float)
    start = float(_losses(problem, x0)[0])
    if steps == 0:
        return x0, start, 0
    z_best, best = _adam(problem, to_z(x0), to_x, steps, float(learning_rate))
    best = float(best)
    if not (math.isfinite(best) and best <= start):
        return x0, start, steps
    return to_x(z_best), best, steps


@eqx.filter_jit
def _adam(problem, z0, to_x, steps, learning_rate):
    def loss(z):
        return problem.refine_loss(to_x(z))

    value_and_grad = jax.value_and_grad(loss)
    optimiser = optax.chain(optax.zero_nans(), optax.adam(learning_rate))

    def step(carry, _):
        z, state, z_best, best = carry
        value, grad = value_and_grad(z)
        better = jnp.isfinite(value) & (value < best)
        z_best = jnp.where(better, z, z_best)
        best = jnp.where(better, value, best)
        updates, state = optimiser.update(grad, state, z)
        z = jnp.clip(optax.apply_updates(z, updates), 0.0, 1.0)
        return (z, state, z_best, best), value

    init = (z0, optimiser.init(z0), z0, jnp.asarray(jnp.inf))
    (_, _, z_best, best), _ = jax.lax.scan(step, init, None, length=steps)
    return z_best, best


def identify(problem: IdentificationProblem, *, key: Key, n_particles: int = 25,
             n_iterations: int = 20, refine_steps: int = 10, progress: bool = False,
             swarm: ParticleSwarm | None = None) -> IdentificationResult:
    """Particle swarm on the feature loss (all particles in one vmapped simulation per
    iteration), then `refine_steps` of gradient descent on the spectral loss from the
    swarm's best."""
    check_key("key", key)
    swarm = swarm or ParticleSwarm(n_particles=n_particles)
    sol = run_pso(problem.swarm_loss, np.asarray(problem.lower), np.asarray(problem.upper),
                  key=key, n_iterations=n_iterations, swarm=swarm,
                  log_scale=np.asarray(problem.log_scale), progress=progress)
    x_swarm = sol.x
    loss_swarm, feat_swarm = (float(v) for v in _losses(problem, x_swarm))
    x, loss_ref, taken = refine(problem, x_swarm, steps=refine_steps)
    feat_ref = float(_losses(problem, x)[1])
    names = problem.names
    return IdentificationResult(
        {n: float(x[i]) for i, n in enumerate(names)},
        {n: float(x_swarm[i]) for i, n in enumerate(names)},
        loss_swarm, loss_ref, feat_swarm, feat_ref, sol.evaluations + taken + 2, taken,
        sol.history_best, sol.history_mean)
