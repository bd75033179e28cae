r"""Bayesian Paris-law model (NumPyro) and its NUTS posterior.

Priors (by default the tutorial's, `method.md` section 6): $m \sim \mathcal N(4, 0.2^2)$,
$\ln C \sim \mathcal N(-23, 1.1^2)$, noise $s \sim \mathcal N(0.001, (10^{-5})^2)$
truncated at 0; optionally $a_0 \sim \mathrm{LogNormal}$ (else fixed). Likelihood:
lognormal with $\zeta = \sqrt{\ln(1 + (s/h)^2)}$, $\eta = \ln h - \zeta^2/2$, so the
measurement has mean $h$ and standard deviation $s$. Here $h = a$ (the tutorial: the
measurement is the crack size), or $h = g(a)$ with `observe = g`, a map from damage size to
the measured indicator: the physics-linked health indicator, where $g$ is the simulated
RMS against spall size (`MonotoneInterpolant`).
"""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
from numpyro.diagnostics import summary
from numpyro.infer import MCMC, NUTS, init_to_value
from numpyro.infer.util import unconstrain_fn

from .._checks import check_chain_method
from .._custom_types import Key
from ._paris import SMALLEST_SIZE, _rate_constant, log_growth, paris_crack


@dataclasses.dataclass(frozen=True)
class ParisPriors:
    r"""Priors of the Paris-law model, each `(loc, scale)`.

    - `m`: Normal of the exponent; `log_c`: Normal of $\ln C$;
    - `noise`: Normal of the measurement standard deviation $s$, truncated at 0 (units of
      the measurement);
    - `a0`: Normal of $\ln a_0$, used when $a_0$ is inferred.
    - `rate_at`: None, or a damage size $a_r$: then `log_c` is the prior of the log growth
      rate there, $\ln(da/dN)|_{a_r} = \ln C + m \ln(\Delta\sigma\sqrt{\pi a_r})$,
      instead of $\ln C$. Across units, $m$ and $\ln C$ are strongly correlated while the
      rate near the initial size is not; this parametrisation gives NUTS a rounder
      posterior and a prior that independent Normals describe.
    - `background`: None, or a Normal of $\ln b$, the healthy level of the indicator,
      inferred when the `observe` map has a background (`PhysicsLinkedIndicator`).

    The defaults are the tutorial's (crack in m, `dsigma` in MPa)."""

    m: tuple[float, float] = (4.0, 0.2)
    log_c: tuple[float, float] = (-23.0, 1.1)
    noise: tuple[float, float] = (1e-3, 1e-5)
    a0: tuple[float, float] = (float(np.log(0.01)), 0.25)
    rate_at: float | None = None
    background: tuple[float, float] | None = None

    def __post_init__(self):
        for name in ("m", "log_c", "noise", "a0", "background"):
            if getattr(self, name) is None:  # only background is optional
                continue
            loc, scale = getattr(self, name)
            if not (np.isfinite(loc) and np.isfinite(scale) and scale > 0):
                raise ValueError(f"prior {name} = {(loc, scale)!r}: loc must be finite and "
                                 f"scale > 0")
        if self.rate_at is not None and not (np.isfinite(self.rate_at) and self.rate_at > 0):
            raise ValueError(f"rate_at must be a positive damage size, got {self.rate_at!r}")

    def _log_dk_term(self, m, dsigma):
        """$m \\ln \\Delta K$ at `rate_at`: the gap between the log rate and $\\ln C$."""
        return m * jnp.log(dsigma * jnp.sqrt(jnp.pi * self.rate_at))

    def log_c_of(self, m, log_rate, dsigma):
        r"""$\ln C$ from $m$ and the log rate at `rate_at`."""
        return log_rate - self._log_dk_term(m, dsigma)

    def log_rate_of(self, m, log_c, dsigma):
        r"""The log growth rate at `rate_at` from $m$ and $\ln C$."""
        return log_c + self._log_dk_term(m, dsigma)


def lognormal_params(mean, sd):
    """`(eta, zeta)`: the lognormal with this mean and standard deviation (the
    likelihood here, and the noisy predicted paths of `rul_samples`)."""
    r = sd / mean
    # For r < 1e-8, sqrt(log1p(r^2)) is r to 1e-16, and r^2 would underflow to a zero
    # width where the mean is huge (a path past its blow-up).
    small = r < 1e-8
    r_safe = jnp.where(small, 1.0, r)
    zeta = jnp.where(small, r, jnp.sqrt(jnp.log1p(r_safe**2)))
    return jnp.log(mean) - zeta**2 / 2, zeta


def paris_model(cycles, dsigma, *, crack_obs=None, a0=None, priors=ParisPriors(),
                observe=None):
    """NumPyro model of measurements `crack_obs` at `cycles`.

    `a0`: a fixed initial damage size, or None to infer it (prior `priors.a0`).
    `observe`: None (the measurement is the damage size itself) or a JAX callable mapping
    damage size to the expected measurement (a `PhysicsLinkedIndicator`, or any monotone
    map such as a `MonotoneInterpolant`). With `priors.background`, the map's healthy
    level is inferred too (`observe.with_background`)."""
    m = numpyro.sample("m", dist.Normal(*priors.m))
    if priors.rate_at is None:
        log_c = numpyro.sample("log_c", dist.Normal(*priors.log_c))
    else:
        log_rate = numpyro.sample("log_rate", dist.Normal(*priors.log_c))
        log_c = numpyro.deterministic("log_c", priors.log_c_of(m, log_rate, dsigma))
    s = numpyro.sample("s", dist.TruncatedNormal(*priors.noise, low=0.0))
    if a0 is None:
        a0 = numpyro.sample("a0", dist.LogNormal(*priors.a0))
    numpyro.deterministic("a", paris_crack(cycles, m, jnp.exp(log_c), dsigma, a0))
    a_safe = continued_crack(cycles, m, jnp.exp(log_c), dsigma, a0)
    if priors.background is not None:
        if observe is None or not hasattr(observe, "with_background"):
            raise ValueError("a background prior needs an observe map with a background "
                             "(PhysicsLinkedIndicator)")
        b = numpyro.sample("background", dist.LogNormal(*priors.background))
        observe = observe.with_background(b)
    h = a_safe if observe is None else observe(a_safe)
    h = jnp.maximum(h, 1e-300)
    eta, zeta = lognormal_params(h, s)
    numpyro.sample("obs", dist.LogNormal(eta, zeta), obs=crack_obs)


A_MAX = 1e3  # m: beyond this the model's crack follows a smooth continuation
LOG_CAP = 100.0  # the model's log crack size is capped here (e^100 m: finite likelihoods)


def continued_crack(cycles, m, c, dsigma, a0, a_max: float = A_MAX):
    r"""`paris_crack` where it is below `a_max`; beyond, where it blows up (m > 2), a
    continuation that keeps growing with $N$ and with the parameters, so that a path past
    its blow-up keeps a gradient that leads back (a constant stand-in would make that
    region a plateau where chains stay).

    With $x = p K N a_0^{-p}$ ($p = 1 - m/2 < 0$), $\ln a = \ln a_0 + \mathrm{log1p}(x)/p$
    reaches $\ln a_{max}$ at $x_0 = \mathrm{expm1}(p \ln(a_{max}/a_0))$; below $x_0$
    (on to the blow-up at $x = -1$ and past it) $\ln a = \ln a_{max} + (x_0 - x)/|p|$:
    continuous (not smooth: the slope drops there by $(a_{max}/a_0)^{|p|}$), increasing,
    with the slope of $\mathrm{log1p}(x)/p$ far from the singularity rather than at it.
    Every branch's log size is capped at `LOG_CAP` (100: a path that grows without bound
    for m <= 2 too), so that the likelihood and its gradient stay finite; the cap is
    reached only some 90 blow-up times past the blow-up."""
    p = 1.0 - m / 2.0
    z = _rate_constant(m, c, dsigma) * cycles * a0 ** (-p)
    pz = p * z
    blows = p < -1e-8
    safe_p = jnp.where(jnp.abs(p) < 1e-8, -1.0, p)
    x0 = jnp.where(blows, jnp.expm1(safe_p * jnp.log(a_max / a0)), -1.0)
    beyond = blows & (pz < x0)
    growth = log_growth(p, z, ~beyond)
    room = LOG_CAP - jnp.log(a0)  # the cap on ln a, as a cap on the growth
    exact = a0 * jnp.exp(jnp.minimum(growth, room))
    log_cont = jnp.log(a_max) + (x0 - pz) / jnp.abs(safe_p)
    return jnp.where(beyond, jnp.exp(jnp.minimum(log_cont, LOG_CAP)), exact)


@dataclasses.dataclass(frozen=True)
class Posterior:
    """NUTS samples and diagnostics.

    - `samples`: name -> array `(chains * draws,)` for `m`, `log_c`, `s` and, when
      present in the model, `log_rate` (`ParisPriors.rate_at`), `background` and `a0`;
      `a0` is always present (the fixed value repeated when not inferred).
    - `summary`: name -> {mean, std, median, 5.0%, 95.0%, n_eff, r_hat}.
    - `divergences`, `warnings`: sampler health.
    - `seconds_with_compile`: wall time of the call; `seconds`: of the sampling alone, only
      measured when `run_nuts(time_compiled=True)` (else None).
    """

    samples: dict
    summary: dict
    divergences: int
    warnings: list
    seconds: float | None
    seconds_with_compile: float
    chains: int


def nuts_notes(stats: dict, divergences: int) -> list[str]:
    """The sampler-health notes of a NUTS run: r-hat > 1.01, effective samples < 100 per
    parameter (`stats`: numpyro's summary per name), either undefined (a chain that
    never moved), any divergence."""
    notes = []
    for n, st in stats.items():
        if not (np.isfinite(st["r_hat"]) and np.isfinite(st["n_eff"])):
            notes.append(f"r_hat and effective samples of {n} are undefined: its chains "
                         "did not move")
            continue
        if st["r_hat"] > 1.01:
            notes.append(f"r_hat of {n} is {st['r_hat']:.4f} (> 1.01): chains disagree")
        if st["n_eff"] < 100:
            notes.append(f"effective samples of {n}: {st['n_eff']:.0f} (< 100)")
    if divergences:
        notes.append(f"{divergences} divergent transitions")
    return notes


def validate_measurements(cycles, crack, *, growing: bool = False,
                          names: tuple[str, str] = ("cycles", "crack (damage) sizes")):
    """Cycles strictly increasing and non-negative, cracks finite and positive; with
    `growing`, the sizes must rise over the record (least-squares slope of log size
    against cycles > 0), as a crack does. `names`: what the two series are called in
    the errors (the two-stage model checks times and an indicator with it)."""
    x_name, y_name = names
    cycles = np.asarray(cycles, dtype=float)
    crack = np.asarray(crack, dtype=float)
    if cycles.ndim != 1 or cycles.shape != crack.shape:
        raise ValueError(f"{x_name} and measurements must be 1-D of one length, got "
                         f"{cycles.shape} and {crack.shape}")
    if cycles.size < 3:
        raise ValueError(f"need at least 3 measurements, got {cycles.size}")
    if not (np.all(np.isfinite(cycles)) and np.all(np.isfinite(crack))):
        raise ValueError("measurements contain NaN or inf")
    if np.any(cycles < 0):
        raise ValueError(f"{x_name} must be >= 0 (negative value found)")
    if np.any(np.diff(cycles) <= 0):
        raise ValueError(f"{x_name} must be sorted, strictly increasing")
    if np.any(crack <= 0):
        raise ValueError(f"{y_name} must be > 0 (negative or zero found)")
    if growing and np.polyfit(cycles, np.log(crack), 1)[0] <= 0:
        raise ValueError(f"the crack sizes do not grow over the record (first {crack[0]:g}, "
                         f"last {crack[-1]:g}; log-linear slope <= 0): a crack only grows; "
                         "check the columns and their order")
    return cycles, crack


def _initial_points(priors: ParisPriors, cycles, dsigma: float, a0, key, n: int) -> list:
    """Where the `n` chains start: each at its own draw from the prior (dispersed, so
    that r-hat can see a chain in another mode), with ln C lowered where needed so that
    its path has not blown up before twice the last measured cycle.

    NumPyro's default start (uniform in (-2, 2) of the unconstrained space) puts ln C
    (prior mean -23) absurdly far from any mode. And a start whose path blows up among
    the measurements is far out on the continuation past the blow-up
    (`continued_crack`), where the likelihood is astronomically small."""
    z = np.asarray(jax.random.normal(key, (n, 5)))
    points = []
    for i in range(n):
        draw = {"m": priors.m[0] + priors.m[1] * z[i, 0],
                "log_c": priors.log_c[0] + priors.log_c[1] * z[i, 1],
                "s": max(priors.noise[0] + priors.noise[1] * z[i, 2],
                         0.1 * max(priors.noise[0], priors.noise[1])),
                "a0": float(np.exp(priors.a0[0] + priors.a0[1] * z[i, 3]))}
        if priors.background is not None:
            draw["background"] = float(np.exp(priors.background[0]
                                              + priors.background[1] * z[i, 4]))
        points.append(_initial_point(priors, cycles, dsigma, a0, draw))
    return points


def _initial_point(priors: ParisPriors, cycles, dsigma: float, a0, draw) -> dict:
    """One start from a prior `draw` (`m`, `log_c` as the prior's coordinate: ln C, or
    the log rate with `rate_at`; `s`, `a0`, `background`), with ln C lowered if needed so
    that the path has not blown up before twice the last measured cycle."""
    m = draw["m"]
    a_init = draw["a0"] if a0 is None else float(a0)
    log_c = draw["log_c"] if priors.rate_at is None else float(
        priors.log_c_of(m, draw["log_c"], dsigma))
    p = 1.0 - m / 2.0
    if p < 0:  # finite blow-up at N_b = a0^p / (-p K), K = C (dsigma sqrt(pi))^m
        log_c_max = (p * np.log(a_init) - np.log(-p * 2.0 * float(cycles[-1]))
                     - m * np.log(dsigma * np.sqrt(np.pi)))
        log_c = min(log_c, log_c_max)
    point = {"m": m, "s": draw["s"], "a0": a_init}
    if priors.rate_at is None:
        point["log_c"] = log_c
    else:
        point["log_rate"] = float(priors.log_rate_of(m, log_c, dsigma))
    if priors.background is not None:
        point["background"] = draw["background"]
    return point


def run_nuts(cycles, crack, dsigma: float, *, key: Key, a0: float | None = 0.01,
             num_samples: int = 1000, num_warmup: int = 1000, num_chains: int = 4,
             priors: ParisPriors = ParisPriors(), observe=None, progress: bool = False,
             time_compiled: bool = False, target_accept: float = 0.9,
             chain_method: str = "vectorized") -> Posterior:
    """NUTS posterior of the Paris-law model (`paris_model`) given measurements `crack`
    at `cycles`. Each chain starts at its own prior draw (ln C lowered where the path
    would blow up before twice the last cycle), so that r-hat can see a chain in another
    mode; warns when r-hat > 1.01, effective samples < 100 per parameter, or any
    divergence. `time_compiled` samples a second time, once compiled, to measure the
    sampling alone (for benchmarks; it doubles the cost). `chain_method`: NumPyro's
    `"vectorized"` (default), `"parallel"` (a chain per device) or `"sequential"`
    (`check_chain_method`)."""
    import time

    cycles, crack = validate_measurements(cycles, crack)
    if not dsigma > 0:
        raise ValueError(f"dsigma must be > 0, got {dsigma}")
    if not isinstance(priors, ParisPriors):
        raise ValueError(f"priors must be ParisPriors, got {type(priors).__name__}")
    if a0 is not None and not (a0 >= SMALLEST_SIZE
                               and (observe is not None or a0 < crack.max() * 10)):
        raise ValueError(f"a0 must be a positive crack size (at least {SMALLEST_SIZE:.3g}), "
                         f"got {a0}")
    k_start, key = jax.random.split(key)
    points = _initial_points(priors, cycles, float(dsigma), a0, k_start, num_chains)
    if a0 is not None:
        for point in points:
            del point["a0"]
    # init_params below are where the chains start; the strategy only keeps NumPyro's
    # own (discarded) search for a start away from raw random points.
    kernel = NUTS(paris_model, target_accept_prob=target_accept,
                  init_strategy=init_to_value(values=points[0]))
    mcmc = MCMC(kernel, num_warmup=num_warmup, num_samples=num_samples,
                num_chains=num_chains, chain_method=check_chain_method(chain_method),
                progress_bar=progress)
    args = (jnp.asarray(cycles), float(dsigma))
    kw = {"crack_obs": jnp.asarray(crack), "a0": a0, "priors": priors, "observe": observe}
    starts = [unconstrain_fn(paris_model, args, kw, point) for point in points]
    init = starts[0] if num_chains == 1 else jax.tree.map(lambda *v: jnp.stack(v), *starts)
    t0 = time.perf_counter()
    mcmc.run(key, *args, extra_fields=("diverging",), init_params=init, **kw)
    jax.block_until_ready(mcmc.get_samples())
    with_compile = time.perf_counter() - t0
    seconds = None
    if time_compiled:
        t0 = time.perf_counter()
        mcmc.run(key, *args, extra_fields=("diverging",), init_params=init,
                 **kw)  # same key and starts: same draws
        jax.block_until_ready(mcmc.get_samples())
        seconds = time.perf_counter() - t0
    grouped = mcmc.get_samples(group_by_chain=True)
    names = [n for n in ("m", "log_c", "log_rate", "s", "a0", "background") if n in grouped]
    stats = summary({n: np.asarray(grouped[n]) for n in names}, group_by_chain=True)
    stats = {n: {k: float(v) for k, v in stats[n].items()} for n in names}
    divergences = int(np.sum(np.asarray(mcmc.get_extra_fields()["diverging"])))
    flat = {n: np.asarray(grouped[n]).reshape(-1) for n in names}
    if "a0" not in flat:
        flat["a0"] = np.full(flat["m"].shape, float(a0))
    notes = nuts_notes(stats, divergences)
    for note in notes:
        warnings.warn(f"NUTS diagnostics: {note}", RuntimeWarning, stacklevel=2)
    return Posterior(flat, stats, divergences, notes, seconds, with_compile, num_chains)
