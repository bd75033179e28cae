"""Identification of model parameters from a measured signal: a particle swarm, then
Levenberg-Marquardt refinement with Jacobians by forward mode through the diffrax
simulation, both on **one objective** (`spectral_loss`, a sum of squared residuals), then
the Gauss-Newton identifiability at the optimum (`_uncertainty.py`)."""

import dataclasses
import math
import warnings

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_band, check_finite, check_key, check_positive
from .._custom_types import Key
from ..dynamics._model import BearingModel
from ..dynamics._operating import OperatingConditions
from ..dynamics._parameters import PARAMETER_NAMES
from ..dynamics._signal import G
from ..dynamics._simulate import SimulationConfig, as_float_arrays, simulate, simulate_batch
from ._loss import FeatureTarget, feature_loss, loss_residuals
from ._pso import PENALTY, ParticleSwarm, run_pso
from ._uncertainty import Uncertainty, gauss_newton_uncertainty


FAULT_FIELDS = ("depth", "width")
# Not a model parameter: the standard deviation (m/s^2) of white sensor noise added to
# every simulation, with the problem's fixed key. Everything in a measured record that
# the model does not make (other machines, the sensor, electronics) raises the spectrum's
# floor; without this nuisance parameter the resonance and damping would be bent to
# imitate it.
NUISANCE = ("noise",)
# Default free parameters and search ranges: the resonator (frequency and damping), the
# Hertzian contact constant, the clearance (load-zone width), the spall depth and the
# sensor noise. Masses stay fixed: frequencies fix only k/m ratios. The damping range
# reaches below the thesis's 2e3 so that 5 % damping of a 2-5 kHz resonance (where CWRU's
# impacts ring) is inside it. The resonance the kr range spans with the default masses:
# 2.1-21 kHz, cut by `make_problem` where it passes 0.45 fs.
DEFAULT_FREE = {
    "kr": (1e8, 1e10), "cr": (5e2, 1e4), "kb": (3e9, 3e10), "c": (1e-7, 1e-5),
    "depth": (2e-7, 2e-5), "noise": (1e-2, 30.0),
}
LOG_SCALE = {"kr", "kb", "c", "depth", "ks", "kp", "cs", "cp", "cr", "noise"}


def resonance_hz(params) -> jax.Array:
    """Upper mode (Hz) of the pedestal-resonator pair, differentiable (the closed form of
    `BearingModel.linear_modes_hz`)."""
    a = (params.kp + params.kr) / params.mp + params.kr / params.mr
    b = params.kp * params.kr / (params.mp * params.mr)
    w2 = 0.5 * (a + jnp.sqrt(a * a - 4.0 * b))
    return jnp.sqrt(w2) / (2.0 * jnp.pi)


def damping_ratio(params) -> jax.Array:
    """The resonator's damping ratio $c_r / (2 \\sqrt{k_r m_r})$, as in
    `ModelParameters.with_resonance`."""
    return params.cr / (2.0 * jnp.sqrt(params.kr * params.mr))


class IdentificationProblem(eqx.Module):
    """Which parameters to fit, in which ranges, against which measured target.

    - `model`: the template `BearingModel` (geometry, fixed parameters, one fault or none).
    - `operating`: the measured record's operating conditions.
    - `names`: free parameters: symbols of `PARAMETER_NAMES`, `depth`/`width` of the
      first fault, or `noise` (the sensor noise's standard deviation, m/s^2).
    - `lower`, `upper`: their bounds (SI); `log_scale`: per name, search in log10.
    - `target`: `FeatureTarget` of the measured signal.
    - `duration`, `config`: each simulation (static); `key`: fixed, so that every particle
      sees the same slip (common random numbers: a deterministic objective).
    - `mesh`: a `jax.sharding.Mesh` over which `batch_loss` (the swarm) spreads its
      particles (`simulate_batch`); None: one device.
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
    mesh: object = eqx.field(static=True, default=None)

    def __check_init__(self):
        for name in self.names:
            if name not in PARAMETER_NAMES + FAULT_FIELDS + NUISANCE:
                raise ValueError(f"cannot identify {name!r}: not a parameter, fault field "
                                 "or 'noise'")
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
        box_to_x, to_z = _box_coordinates(self)
        return (lambda z: box_to_x(jnp.clip(z, 0.0, 1.0))), to_z

    def noise_at(self, x):
        """The sensor-noise standard deviation (m/s^2) at `x`: 0 unless `noise` is free."""
        if "noise" in self.names:
            return x[self.names.index("noise")]
        return jnp.asarray(0.0)

    def simulate_at(self, x, config: SimulationConfig | None = None):
        return simulate(self.model_at(x), self.operating, duration=self.duration,
                        fs=self.target.fs, key=self.key, noise_std=self.noise_at(x),
                        config=config or self.config)

    def residuals(self, x, config: SimulationConfig | None = None):
        """`loss_residuals` at `x`: the objective is their sum of squares. NaN where the
        simulation fails."""
        sig = self.simulate_at(x, config)
        return self._residuals_of(sig.acceleration, sig.ok)

    def _residuals_of(self, acceleration, ok):
        r = loss_residuals(acceleration / G, self.target)
        return jnp.where(ok, r, jnp.nan)

    @staticmethod
    def _penalised(r):
        value = jnp.sum(r**2)
        return jnp.where(jnp.isfinite(value), value, PENALTY)

    def loss(self, x):
        """The objective at `x`, the one both the swarm and the refinement minimise
        (`spectral_loss`); `PENALTY` when the simulation fails."""
        return self._penalised(self.residuals(x))

    def batch_loss(self, xs):
        """`loss` at every row of `xs` `(n, dims)`, the rows simulated as one
        `simulate_batch` (the same values as a vmapped `loss`, to rounding), spread over
        `mesh` when there is one: the swarm's objective over several devices. On one
        device a vmapped `loss` is faster for a swarm, whose particles share the speed,
        slip and spall place (vmap computes their kinematics once, `simulate_batch` once
        per member)."""
        models = jax.vmap(self.model_at)(xs)
        operating, keys = jax.vmap(lambda _: (self.operating, self.key))(xs)
        sig = simulate_batch(models, operating, duration=self.duration, fs=self.target.fs,
                             key=keys, noise_std=jax.vmap(self.noise_at)(xs),
                             config=self.config, mesh=self.mesh)
        r = jax.vmap(self._residuals_of)(sig.acceleration, sig.ok)
        return jax.vmap(self._penalised)(r)

    def feature_loss(self, x):
        """The thesis's feature-matching loss at `x` (penalty when the simulation fails),
        reported beside the objective."""
        sig = self.simulate_at(x)
        value = feature_loss(sig.acceleration / G, self.target)
        return jnp.where(sig.ok & jnp.isfinite(value), value, PENALTY)

    def search_coordinates(self):
        """`(to_x, to_u)` between SI values and the search coordinates (log10 where
        `log_scale`), unclipped."""
        log = jnp.asarray(self.log_scale)

        def to_x(u):
            return jnp.where(log, 10.0 ** u, u)

        def to_u(x):
            x = jnp.asarray(x, dtype=float)
            return jnp.where(log, jnp.log10(jnp.where(log, x, 1.0)), x)

        return to_x, to_u


def _visible_kr_range(model, kr_range, fs):
    """The default `kr` range cut where the resonance it implies (with the template's
    masses and pedestal spring) passes 0.45 fs, the top of the spectrum the objective
    compares: above it the record holds nothing of the resonance and the swarm drifts
    where nothing changes the fit (on a 12 kHz CWRU record it went to 21 kHz)."""
    params = model.params
    top = 0.45 * fs
    try:
        kr_top = float(params.with_resonance(top).kr)
    except ValueError:  # 0.45 fs is below the pedestal mode
        kr_top = 0.0
    if not kr_top > 0 or kr_top <= kr_range[0]:
        raise ValueError(
            f"sampling rate {fs:g} Hz is too low to identify the resonance: 0.45 fs = "
            f"{top:g} Hz lies below the lowest resonance the kr range "
            f"({kr_range[0]:.3g}-{kr_range[1]:.3g} N/m) gives; pass bounds={{'kr': ...}} "
            "or leave kr out of the names")
    return (kr_range[0], min(kr_range[1], kr_top))


def make_problem(model: BearingModel, operating: OperatingConditions, measured, fs: float,
                 *, band, target_hz: float, names=None, bounds=None, duration=0.2,
                 dt_max=4e-6, key: Key, nperseg=None, mesh=None) -> IdentificationProblem:
    """An `IdentificationProblem` with the default free parameters (`DEFAULT_FREE`) unless
    `names`/`bounds` ({name: (lo, hi)}) say otherwise. `measured` is in g. The default
    `kr` range stops where the resonance passes 0.45 fs (`_visible_kr_range`).

    `nperseg`, the Welch segment of both spectra, defaults to the largest power of two
    that gives the simulated record at least 16 half-overlapping segments (256 for 0.2 s
    at 12 kHz, 512 for 0.1 s at 48 kHz), at least 64: fewer segments make the simulated
    spectrum too noisy to compare. `mesh`: spread the swarm's particles over the devices
    of this `jax.sharding.Mesh` (`IdentificationProblem.mesh`)."""
    check_key("key", key)
    check_positive("fs", fs)
    check_positive("duration", duration)
    check_positive("dt_max", dt_max)
    if nperseg is None:
        nperseg = max(64, 2 ** int(math.floor(math.log2(max(duration * fs / 8.5, 1.0)))))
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
    given = dict(bounds or {})
    bounds = {**DEFAULT_FREE, **given}
    missing = [n for n in names if n not in bounds]
    if missing:
        raise ValueError(f"no bounds for {missing}")
    if "kr" in names and "kr" not in given:
        bounds["kr"] = _visible_kr_range(model, bounds["kr"], fs)
    target = FeatureTarget.from_signal(measured, fs, band, target_hz, nperseg=nperseg,
                                       segment=round(duration * fs))
    return IdentificationProblem(
        as_float_arrays(model), as_float_arrays(operating), names,
        [bounds[n][0] for n in names], [bounds[n][1] for n in names],
        [n in LOG_SCALE for n in names], target, float(duration),
        SimulationConfig(dt_max=dt_max), key, mesh)


@dataclasses.dataclass(frozen=True)
class IdentificationResult:
    """What `identify` found.

    - `parameters`: the free parameters by name (SI) after refinement;
      `swarm_parameters`: at the swarm's best.
    - `loss_swarm`, `loss_refined`: **the objective** (`IdentificationProblem.loss`, the
      one both phases minimise) at those two points; `loss_refined <= loss_swarm` by
      construction (the refinement keeps its best iterate, the start included).
    - `feature_loss_swarm`, `feature_loss_refined`: the thesis's feature loss at both
      (reported, not minimised).
    - `simulations`: forward simulations spent: swarm evaluations, one per
      Levenberg-Marquardt evaluation (each with its forward-mode Jacobian, one tangent
      per parameter), the two feature losses and the identifiability's.
    - `refine_steps`: taken by the refinement whose result is kept (0 if none beat the
      swarm); `history_best`, `history_mean`: the swarm's, per iteration;
      `history_refine`: that refinement's best-so-far objective after each step.
    - `uncertainty`: the `Uncertainty` at `parameters`, or None if not asked for.
    """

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
    history_refine: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    uncertainty: Uncertainty | None = None


@eqx.filter_jit
def _loss_at(problem, x):
    return problem.loss(x)


@eqx.filter_jit
def _feature_loss_at(problem, x):
    return problem.feature_loss(x)


def _box_coordinates(problem):
    """`z -> x` from the unit box (unclipped: the caller keeps `z` in [0, 1]), and
    `x -> z`."""
    to_x_u, to_u = problem.search_coordinates()
    log = np.asarray(problem.log_scale)
    lo = np.where(log, np.log10(np.where(log, problem.lower, 1.0)), problem.lower)
    hi = np.where(log, np.log10(np.where(log, problem.upper, 1.0)), problem.upper)
    lo_j, span = jnp.asarray(lo), jnp.asarray(hi - lo)

    def to_x(z):
        return to_x_u(lo_j + span * z)

    def to_z(x):
        return (to_u(x) - lo_j) / span

    return to_x, to_z


def _box_residuals(problem, z, config=None):
    """Residuals at the unit-box point `z`, a large finite stand-in where the simulation
    fails."""
    to_x, _ = _box_coordinates(problem)
    r = problem.residuals(to_x(z), config)
    return jnp.where(jnp.isfinite(r), r, np.sqrt(PENALTY))


@eqx.filter_jit
def _box_loss(problem, z):
    return jnp.sum(_box_residuals(problem, z) ** 2)


@eqx.filter_jit
def _linearised(problem, z):
    """Residuals and their Jacobian at the unit-box point `z`, by forward mode through
    diffrax (one tangent per parameter). Compiled once per problem: the coordinates are
    derived from `problem` inside."""
    config = dataclasses.replace(problem.config, adjoint=diffrax.ForwardMode())
    r, jvp = jax.linearize(lambda zz: _box_residuals(problem, zz, config), z)
    return r, jax.vmap(jvp, out_axes=1)(jnp.eye(z.shape[0], dtype=z.dtype))


def refine(problem: IdentificationProblem, x0, *, steps: int = 10, damping: float = 1e-2,
           progress: bool = False):
    """Levenberg-Marquardt on the objective `problem.loss` (a sum of squared residuals)
    from `x0`, in the unit box of the search space (log10 where asked).

    Each step takes the Jacobian of the residuals by forward mode through the simulation
    (one simulation with one tangent per free parameter), solves
    $(J^\\top J + \\lambda\\,\\mathrm{diag}\\,J^\\top J)\\,\\delta = -J^\\top r$,
    projects the step into the box and accepts it only if the loss falls ($\\lambda$
    divided by 3; otherwise multiplied by 4 and the step retried from the same point;
    a refused trial costs one simulation, an accepted one its Jacobian too). So the point
    returned is the best one seen, `x0` included. A failed simulation's residuals are a
    large finite stand-in, so such a step is refused, never taken. The loop stops early
    once the damping saturates (no step helps). `progress` shows a tqdm bar.

    Written here rather than `optimistix.LevenbergMarquardt`: that solver has no bounds,
    and a fixed budget of steps on a rough loss wants a visible, resumable loop that
    reports every step's loss.

    **Returns:** `(x, loss, accepted, history)`: `accepted` the number of steps that
    lowered the loss, `history` the loss after each trial (the best so far).
    """
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
        raise ValueError(f"refine steps must be a non-negative integer, got {steps!r}")
    steps = int(steps)
    check_positive("damping", damping)
    to_x, to_z = _box_coordinates(problem)
    x0 = jnp.asarray(x0, dtype=float)
    if steps == 0:
        return x0, float(_loss_at(problem, x0)), 0, np.zeros(0)
    z = jnp.clip(to_z(x0), 0.0, 1.0)
    r, jac = (np.asarray(v) for v in _linearised(problem, z))
    if not np.all(np.isfinite(jac)):
        raise ValueError("the Jacobian of the residuals is not finite at the start point: "
                         "refinement cannot move from it")
    best = float(np.sum(r**2))
    start_ok = best < PENALTY
    lam = float(damping)
    accepted = 0
    history = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, desc="Levenberg-Marquardt")
    for _ in range(steps):
        a = jac.T @ jac
        g = jac.T @ r
        scale = np.maximum(np.diag(a), 1e-12 * max(float(np.max(np.diag(a))), 1e-300))
        try:
            delta = np.linalg.solve(a + lam * np.diag(scale), -g)
        except np.linalg.LinAlgError:
            delta = np.zeros_like(g)
        z_try = jnp.clip(z + jnp.asarray(delta), 0.0, 1.0)
        value = float(_box_loss(problem, z_try))
        moved = bool(jnp.any(z_try != z))
        if moved and np.isfinite(value) and value < best:
            r_try, jac_try = (np.asarray(v) for v in _linearised(problem, z_try))
            if np.all(np.isfinite(jac_try)):
                z, r, jac, best = z_try, r_try, jac_try, float(np.sum(r_try**2))
                accepted += 1
                lam = max(lam / 3.0, 1e-9)
            else:
                lam = min(lam * 4.0, 1e9)
        else:
            lam = min(lam * 4.0, 1e9)
        history.append(best)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{best:.4g}")
        if lam >= 1e9:
            break
    if bar is not None:
        bar.close()
    if not start_ok and best >= PENALTY:
        return x0, float(PENALTY), accepted, np.asarray(history)
    return to_x(z), best, accepted, np.asarray(history)


def uncertainty(problem: IdentificationProblem, x, *, lag=None) -> Uncertainty:
    """Gauss-Newton identifiability of the objective at `x` (`gauss_newton_uncertainty`):
    the Jacobian of `problem.residuals` by forward mode through diffrax
    (`diffrax.ForwardMode`, one tangent per free parameter; the refinement's compiled
    linearisation, reused), in the search coordinates (log10 where `log_scale`). The PSD
    residuals are one correlated series; the feature residuals count as independent.
    Also gives the resonance frequency (Hz) and damping ratio the parameters imply."""
    to_x, to_u = problem.search_coordinates()
    _, to_z = _box_coordinates(problem)
    lo_u, hi_u = to_u(jnp.asarray(problem.lower)), to_u(jnp.asarray(problem.upper))
    x = jnp.asarray(x, dtype=float)
    r, jac_z = (np.asarray(v) for v in _linearised(problem, to_z(x)))
    if np.any(r == np.sqrt(PENALTY)):
        raise ValueError("the simulation fails at this point: no uncertainty can be computed")
    jac_u = jac_z / np.asarray(hi_u - lo_u)[None, :]  # z = (u - lo) / span

    def derived_of(which):
        return lambda x_: which(problem.model_at(x_).params)

    derived = {"resonance_hz": derived_of(resonance_hz),
               "damping_ratio": derived_of(damping_ratio)}
    return gauss_newton_uncertainty(None, to_u(x), problem.names, problem.log_scale,
                                    to_x=to_x, n_series=len(problem.target.mask), lag=lag,
                                    derived=derived, bounds=(lo_u, hi_u),
                                    linearised=(r, jac_u))


def refine_starts(problem: IdentificationProblem, solution, count: int,
                  min_distance: float = 0.1) -> list:
    """Up to `count` starting points for refinement from a swarm's personal bests: its
    best, then the next best that lie at least `min_distance` (in the unit search box)
    from every one already chosen, so that each start explores another basin."""
    to_x, _ = problem.search_coordinates()
    _, to_z = problem.unit_box()
    best_f = np.asarray(solution.state.best_f)
    xs = jax.vmap(to_x)(solution.state.best_u)
    zs = np.asarray(jax.vmap(to_z)(xs))
    chosen = []
    for i in np.argsort(best_f, kind="stable"):
        if not np.isfinite(best_f[i]) or best_f[i] >= PENALTY:
            continue
        if all(np.linalg.norm(zs[i] - zs[j]) >= min_distance for j in chosen):
            chosen.append(int(i))
        if len(chosen) == count:
            break
    return [xs[i] for i in chosen] or [solution.x]


def _warn_if_poor(problem, x, unc):
    """Say so when a result cannot be trusted: most parameters at the search box's edge,
    a noise level above the record's own RMS (the fit calls the record noise), or a
    point that is not a minimum (the Gauss-Newton model predicts over 5 % lower one step
    away; Levenberg-Marquardt found no step that does, so the loss is far from its
    quadratic model there, or the refinement stopped early)."""
    hints = "raise the swarm (particles, iterations) or the refinement steps"
    if unc is not None and len(unc.at_bound) * 2 > len(problem.names):
        warnings.warn(f"{len(unc.at_bound)} of the {len(problem.names)} free parameters ended "
                      f"at the search bounds ({', '.join(unc.at_bound)}): the fit is "
                      f"unreliable; {hints}", RuntimeWarning, stacklevel=3)
    if "noise" in problem.names:
        noise_g = float(x[problem.names.index("noise")]) / G
        record_rms = float(problem.target.features[0])
        if noise_g > record_rms:
            warnings.warn(f"the identified noise ({noise_g:.3g} g) exceeds the record's RMS "
                          f"({record_rms:.3g} g): the model explains the record as noise; "
                          f"{hints}", RuntimeWarning, stacklevel=3)
    if unc is not None and unc.decrement > 0.05 * unc.loss:
        warnings.warn(f"not at a minimum, or far from linear there: the Gauss-Newton model "
                      f"predicts the loss {unc.decrement:.3g} lower (of {unc.loss:.3g}) one "
                      f"step away; {hints}", RuntimeWarning, stacklevel=3)


def identify(problem: IdentificationProblem, *, key: Key, n_particles: int = 25,
             n_iterations: int = 20, refine_steps: int = 10, n_starts: int = 3,
             progress: bool = False, with_uncertainty: bool = True,
             swarm: ParticleSwarm | None = None) -> IdentificationResult:
    """Particle swarm on the objective (all particles in one vmapped simulation per
    iteration), then `refine_steps` of Levenberg-Marquardt on the same objective from
    each of `n_starts` distinct personal bests of the swarm (`refine_starts`, its best
    first), keeping the best result, then (`with_uncertainty`) the identifiability
    there. `progress` shows a tqdm bar per phase.

    Several starts because one swarm of the default size does not always end in the
    basin of the global optimum: on a recovery case (3 kHz resonance, seed 1 of
    `experiments/identify_cwru.py`) the single start ended at loss 0.044 with the
    resonance 6 % high, against 0.019 at the truth."""
    check_key("key", key)
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ValueError(f"n_starts must be an integer >= 1, got {n_starts!r}")
    swarm = swarm or ParticleSwarm(n_particles=n_particles)
    # On one device the particles go through a vmapped loss: they share the speed, the
    # slip draw and the spall's place, so vmap computes the balls' kinematics once for
    # the whole swarm (2.8 s per batch of 25 on the CWRU record against 7.4 s through
    # simulate_batch, BENCHMARKS.md). Over a mesh, batch_loss spreads them over devices.
    if problem.mesh is None:
        objective, vectorized = problem.loss, False
    else:
        objective, vectorized = problem.batch_loss, True
    sol = run_pso(objective, np.asarray(problem.lower), np.asarray(problem.upper),
                  key=key, n_iterations=n_iterations, swarm=swarm,
                  log_scale=np.asarray(problem.log_scale), progress=progress,
                  vectorized=vectorized)
    x_swarm = sol.x
    loss_swarm = float(sol.value)
    x, loss_ref, taken, hist_ref = x_swarm, loss_swarm, 0, np.zeros(0)
    refine_sims = 0
    if refine_steps:
        for start in refine_starts(problem, sol, n_starts):
            x_s, loss_s, taken_s, hist_s = refine(problem, start, steps=refine_steps,
                                                  progress=progress)
            refine_sims += 1 + len(hist_s) + taken_s  # start, trials, accepted Jacobians
            if loss_s < loss_ref:
                x, loss_ref, taken, hist_ref = x_s, loss_s, taken_s, hist_s
    feat_swarm = float(_feature_loss_at(problem, x_swarm))
    feat_ref = float(_feature_loss_at(problem, x))
    unc = None
    if with_uncertainty:
        if progress:
            print("identifiability: Gauss-Newton information by forward mode "
                  f"({len(problem.names)} tangents)", flush=True)
        try:
            unc = uncertainty(problem, x)
        except ValueError as err:  # a failed simulation there: keep the result, say so
            warnings.warn(f"no identifiability analysis: {err}", RuntimeWarning,
                          stacklevel=2)
    _warn_if_poor(problem, x, unc)
    names = problem.names
    return IdentificationResult(
        {n: float(x[i]) for i, n in enumerate(names)},
        {n: float(x_swarm[i]) for i, n in enumerate(names)},
        loss_swarm, loss_ref, feat_swarm, feat_ref,
        sol.evaluations + refine_sims + 2 + (1 if with_uncertainty else 0), taken,
        sol.history_best, sol.history_mean, hist_ref, unc)
