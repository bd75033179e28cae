r"""Particle swarm optimisation with every particle's objective in one vmapped call.

Kennedy & Eberhart (1995) with the thesis's settings (`method.md` section 3, Table 3.1):

$$v \leftarrow w v + c_1 r_1 (p - x) + c_2 r_2 (g - x), \quad |v| \le v_{max}, \quad
x \leftarrow \mathrm{clip}(x + v, x_{min}, x_{max})$$

with the inertia $w$ falling linearly from 0.8 to 0.3, $c_1 = 3$, $c_2 = 2$,
$v_{max} = 0.06 (x_{max} - x_{min})$, and velocities drawn symmetrically (erratum 7: not
`2 (rand - 0.6)`). Dimensions whose range spans decades can be searched in log10 space.
Personal and global bests are seeded from the initial population. evosax's PSO is
reported not to do this (peers.md).
"""

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._checks import check_key
from .._custom_types import Key


PENALTY = 1e6  # objective value given to a particle whose evaluation is not finite


class _SwarmState(eqx.Module):
    u: Float[Array, "particles dims"]  # positions in search space (log10 where asked)
    v: Float[Array, "particles dims"]
    f: Float[Array, " particles"]
    best_u: Float[Array, "particles dims"]
    best_f: Float[Array, " particles"]
    key: Key
    iteration: Int[Array, ""]
    evaluations: Int[Array, ""]


class ParticleSwarm(eqx.Module):
    """Hyper-parameters of the swarm (static: they set shapes or are constants)."""

    n_particles: int = eqx.field(static=True, default=25)
    inertia_start: float = eqx.field(static=True, default=0.8)
    inertia_end: float = eqx.field(static=True, default=0.3)
    cognitive: float = eqx.field(static=True, default=3.0)
    social: float = eqx.field(static=True, default=2.0)
    vmax_fraction: float = eqx.field(static=True, default=0.06)

    def __check_init__(self):
        n = self.n_particles
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ValueError(f"n_particles must be an integer >= 2, got {n!r}")
        for name in ("inertia_start", "inertia_end", "cognitive", "social"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not 0 < self.vmax_fraction <= 1:
            raise ValueError(f"vmax_fraction must lie in (0, 1], got {self.vmax_fraction}")

    def evaluate(self, fn, u, to_x, vectorized: bool = False):
        """The objective of every particle at positions `u` (search space), one vmapped
        call (`vectorized`: `fn` takes every particle's point at once, shape
        `(n_particles, dims)`); non-finite values become `PENALTY`."""
        if vectorized:
            f = fn(jax.vmap(to_x)(u))
        else:
            f = jax.vmap(lambda ui: fn(to_x(ui)))(u)
        return jnp.where(jnp.isfinite(f), f, PENALTY)

    def draw(self, lo_u, hi_u, key: Key):
        """The initial positions and velocities, uniform in the box and in +-vmax."""
        k_x, k_v, key = jax.random.split(key, 3)
        span = hi_u - lo_u
        shape = (self.n_particles, lo_u.shape[0])
        u = lo_u + span * jax.random.uniform(k_x, shape)
        vmax = self.vmax_fraction * span
        v = vmax * jax.random.uniform(k_v, shape, minval=-1.0, maxval=1.0)
        return u, v, key

    def start(self, u, v, f, key) -> _SwarmState:
        """The state of the initial population: its own personal bests."""
        return _SwarmState(u, v, f, u, f, key, jnp.array(0), jnp.array(self.n_particles))

    def move(self, state: _SwarmState, lo_u, hi_u, n_iterations):
        """The next positions and velocities (the update rule of the module docstring)."""
        frac = jnp.minimum(state.iteration / jnp.maximum(n_iterations - 1, 1), 1.0)
        w = self.inertia_start + (self.inertia_end - self.inertia_start) * frac
        k1, k2, key = jax.random.split(state.key, 3)
        r1 = jax.random.uniform(k1, state.u.shape)
        r2 = jax.random.uniform(k2, state.u.shape)
        g = state.best_u[jnp.argmin(state.best_f)]
        vmax = self.vmax_fraction * (hi_u - lo_u)
        v = w * state.v + self.cognitive * r1 * (state.best_u - state.u) \
            + self.social * r2 * (g[None, :] - state.u)
        v = jnp.clip(v, -vmax, vmax)
        u = jnp.clip(state.u + v, lo_u, hi_u)
        return u, v, key

    def accept(self, state: _SwarmState, u, v, f, key) -> _SwarmState:
        """The state after the particles moved to `u` and scored `f`: better personal
        bests replace the old."""
        better = f < state.best_f
        best_u = jnp.where(better[:, None], u, state.best_u)
        best_f = jnp.where(better, f, state.best_f)
        return _SwarmState(u, v, f, best_u, best_f, key, state.iteration + 1,
                           state.evaluations + self.n_particles)

    def init(self, fn, lo_u, hi_u, to_x, key: Key, vectorized: bool = False) -> _SwarmState:
        """`draw`, `evaluate` and `start` in one."""
        u, v, key = self.draw(lo_u, hi_u, key)
        return self.start(u, v, self.evaluate(fn, u, to_x, vectorized), key)

    def step(self, fn, state: _SwarmState, lo_u, hi_u, to_x, n_iterations,
             vectorized: bool = False) -> _SwarmState:
        """`move`, `evaluate` and `accept` in one: an iteration."""
        u, v, key = self.move(state, lo_u, hi_u, n_iterations)
        return self.accept(state, u, v, self.evaluate(fn, u, to_x, vectorized), key)


class SwarmSolution(eqx.Module):
    """Result of `run_pso`.

    - `x`: best position found (original units), `value`: its objective.
    - `history_best`, `history_mean`: per iteration (index 0 = initial population), best
      so far and mean of the current particles.
    - `evaluations`: objective evaluations spent. `state`: pass to `run_pso(state=...)`
      to resume.
    """

    x: Float[Array, " dims"]
    value: Float[Array, ""]
    history_best: np.ndarray
    history_mean: np.ndarray
    evaluations: int
    state: _SwarmState


def _check_bounds(lower, upper, log_scale):
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.ndim != 1 or lower.shape != upper.shape or lower.size == 0:
        raise ValueError(f"bounds must be 1-D of one length, got {lower.shape}, {upper.shape}")
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
        raise ValueError("bounds must be finite (NaN or inf found)")
    if np.any(lower >= upper):
        bad = np.nonzero(lower >= upper)[0].tolist()
        raise ValueError(f"inverted or empty bounds: lower >= upper in dimension(s) {bad}")
    log = np.zeros(lower.shape, bool) if log_scale is None else np.asarray(log_scale, bool)
    if log.shape != lower.shape:
        raise ValueError(f"log_scale must have shape {lower.shape}, got {log.shape}")
    if np.any(log & (lower <= 0)):
        raise ValueError("log-scale dimensions need positive bounds")
    return lower, upper, log


def _transforms(log):
    log = jnp.asarray(log)

    def to_u(x):
        return jnp.where(log, jnp.log10(jnp.where(log, x, 1.0)), x)

    def to_x(u):
        return jnp.where(log, 10.0 ** u, u)

    return to_u, to_x


# The objective is compiled once (`_evaluate`) and serves the initial population and every
# iteration: the swarm's own arithmetic around it is compiled apart (`_draw`, `_move`,
# `_accept`), so that a simulation-based objective, whose compilation takes 10-25 s, is
# not compiled twice (once inside an initialisation, once inside an iteration).
@eqx.filter_jit
def _evaluate(swarm, fn, u, log, vectorized):
    _, to_x = _transforms(log)
    return swarm.evaluate(fn, u, to_x, vectorized)


_draw = eqx.filter_jit(lambda swarm, lo_u, hi_u, key: swarm.draw(lo_u, hi_u, key))
_start = eqx.filter_jit(lambda swarm, u, v, f, key: swarm.start(u, v, f, key))
_move = eqx.filter_jit(lambda swarm, state, lo_u, hi_u, n: swarm.move(state, lo_u, hi_u, n))
_accept = eqx.filter_jit(lambda swarm, state, u, v, f, key: swarm.accept(state, u, v, f, key))


def run_pso(
    fn,
    lower: Float[Array, " dims"],
    upper: Float[Array, " dims"],
    *,
    key: Key,
    n_iterations: int = 50,
    swarm: ParticleSwarm = ParticleSwarm(),
    log_scale: Bool[Array, " dims"] | None = None,
    tolerance: float | None = None,
    state: _SwarmState | None = None,
    chunk: int = 1,
    progress: bool = False,
    vectorized: bool = False,
) -> SwarmSolution:
    """Minimise `fn(x) -> scalar` over the box `[lower, upper]` with a particle swarm.

    **Arguments:**

    - `fn`: objective of one particle; it is vmapped over the swarm. Non-finite values are
      replaced by a large finite penalty.
    - `lower`, `upper`: bounds, shape `(dims,)`; inverted or non-finite bounds are errors.
    - `key`: PRNG key (same key, same result).
    - `n_iterations`: iterations after the initial population.
    - `swarm`: `ParticleSwarm` hyper-parameters (defaults: the thesis's).
    - `log_scale`: per dimension, search in log10 space.
    - `tolerance`: stop early once the best value is below it.
    - `state`: a previous `SwarmSolution.state`, to resume.
    - `chunk`: iterations between progress updates and `tolerance` checks.
    - `progress`: show a tqdm progress bar.
    - `vectorized`: `fn` takes every particle's point at once, shape
      `(n_particles, dims)`, and returns `(n_particles,)`: how an objective built on
      `simulate_batch` (as `IdentificationProblem.batch_loss`) runs the whole swarm as
      one batch; otherwise `fn` scores one point and is vmapped.
    """
    check_key("key", key)
    lower, upper, log = _check_bounds(lower, upper, log_scale)
    if n_iterations < 0 or chunk < 1:
        raise ValueError("n_iterations must be >= 0 and chunk >= 1")
    if tolerance is not None and not math.isfinite(tolerance):
        raise ValueError(f"tolerance must be a finite number, got {tolerance!r}")
    to_u, _ = _transforms(log)
    lo_u, hi_u = to_u(jnp.asarray(lower)), to_u(jnp.asarray(upper))
    log_j = jnp.asarray(log)
    if state is None:
        u, v, key = _draw(swarm, lo_u, hi_u, key)
        state = _start(swarm, u, v, _evaluate(swarm, fn, u, log_j, vectorized), key)
        hist_best, hist_mean = [float(jnp.min(state.best_f))], [float(jnp.mean(state.f))]
    else:
        hist_best, hist_mean = [], []
    done = 0
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_iterations, desc="particle swarm")
    while done < n_iterations:
        if tolerance is not None and float(jnp.min(state.best_f)) < tolerance:
            break
        length = min(chunk, n_iterations - done)
        for _ in range(length):
            u, v, k = _move(swarm, state, lo_u, hi_u, jnp.asarray(n_iterations))
            f = _evaluate(swarm, fn, u, log_j, vectorized)
            state = _accept(swarm, state, u, v, f, k)
            hist_best.append(float(jnp.min(state.best_f)))
            hist_mean.append(float(jnp.mean(state.f)))
        done += length
        if bar is not None:
            bar.update(length)
            bar.set_postfix(best=f"{hist_best[-1]:.4g}")
    if bar is not None:
        bar.close()
    i = jnp.argmin(state.best_f)
    if float(state.best_f[i]) >= PENALTY:
        warnings.warn(f"every one of the {int(state.evaluations)} evaluations was NaN or inf "
                      "(scored as the penalty): the returned point is meaningless",
                      RuntimeWarning, stacklevel=2)
    _, to_x = _transforms(log)
    return SwarmSolution(to_x(state.best_u[i]), state.best_f[i], np.asarray(hist_best),
                         np.asarray(hist_mean), int(state.evaluations), state)
