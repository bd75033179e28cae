r"""Two-stage degradation of one unit: a healthy stage, an inferred onset, a propagation
stage that ends in failure (NumPyro).

The observation is $y_k = \ln h_k$, the log of a health indicator normalised by its
healthy level, at times $t_k$. The latent path:

- time since onset $x(t) = w\,\mathrm{softplus}((t - \tau)/w)$ (the hinge at the onset
  $\tau$, smoothed over $w$ so that the posterior is differentiable in $\tau$);
- propagation fraction $s = \min(x / D, 1)$: 0 while healthy, 1 at failure, reached a
  propagation time $D$ after the onset;
- $\ln h(t) = \beta + A\,u(s)$: $\beta$ the healthy level, $A = \ln(L / b)$ the rise
  from it to the level $L$ at failure, $u$ the shape of the rise (`Propagation`).

Failure is at $T_f = \tau + D$, where $x = D$ without the smoothing; the smoothed path
reaches $L$ a little earlier, at $\tau + w \ln(e^{D/w} - 1) \approx \tau + D - w e^{-D/w}$
(0.46 $w$ early when $D = w$, below 0.003 $w$ when $D > 6 w$; FEMTO's $w$ is half a
100 s block). The RUL of a draw is $T_f - t_{now}$ (0 when already past), with no
evaluation grid and no measurement noise in it, and every draw fails (its percentiles
are unconditional). A unit whose indicator is still flat gets its RUL from the time to
onset plus the propagation time.

Measurement noise belongs to the observations: Student-t ($\nu$ = 5; FEMTO's indicators
jump) of scale $\sigma (1 + \kappa u)$, growing with the indicator.

The prior of $(\ln\tau, \ln D, \ln A, \ln\sigma[, m], \ln\kappa)$ is a multivariate
Normal, usually the population predictive of run-to-failure units
(`fit_population` -> `Population.prior_for`); $\beta \sim \mathcal N$ apart.
"""

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
from numpyro.diagnostics import summary
from numpyro.infer import MCMC, NUTS, init_to_sample

from .._checks import check_chain_method, check_key, check_nuts_settings
from ._paris_bayes import nuts_notes, validate_measurements


NU = 5.0  # Student-t degrees of freedom of the observation noise


@dataclasses.dataclass(frozen=True)
class Propagation:
    r"""The shape $u(s)$, $u(0) = 0$, $u(1) = 1$, of the rise from onset to failure.

    - `"exponential"`: $u = s$; the indicator grows exponentially in time.
    - `"paris"`: the Paris law $da/dN = C (\Delta\sigma\sqrt{\pi a})^m$ from $a_0$ at the
      onset to $a_f$ at failure in normalised time: $a^p = a_0^p + (a_f^p - a_0^p) s$,
      $p = 1 - m/2$ (the closed form of `paris_crack` with $C$ eliminated by $D$), with
      the indicator proportional to $a$: $u = \ln(1 + \mathrm{expm1}(pA) s) / (pA)$.
      $m = 2$ is the exponential shape; $m > 2$ accelerates. $m$ is inferred.
    - `"paris"` with `observe` (a monotone JAX map $g$ from spall size to indicator, e.g.
      a `PhysicsLinkedIndicator`) and sizes `a0` -> `af`: the spall follows the same law
      and $u = \ln(g(a)/g(a_0)) / \ln(g(a_f)/g(a_0))$: the physics says how the
      indicator rises with the spall.
    """

    kind: str = "exponential"
    observe: object = None
    a0: float | None = None
    af: float | None = None

    def __post_init__(self):
        if self.kind not in ("exponential", "paris"):
            raise ValueError(f"propagation must be 'exponential' or 'paris', got "
                             f"{self.kind!r}")
        if self.observe is None:
            if self.a0 is not None or self.af is not None:
                raise ValueError("spall sizes a0/af are used only with an observe map "
                                 f"(got a0={self.a0!r}, af={self.af!r} without one)")
        else:
            if self.kind != "paris":
                raise ValueError("an observe map needs the 'paris' propagation")
            if not (self.a0 and self.af and 0 < self.a0 < self.af):
                raise ValueError(f"an observe map needs spall sizes 0 < a0 < af, got "
                                 f"a0={self.a0!r}, af={self.af!r}")
            g0, gf = (float(self.observe(jnp.asarray(float(a)))) for a in (self.a0, self.af))
            if not (np.isfinite(g0) and np.isfinite(gf) and 0 < g0 < gf):
                raise ValueError(f"the observe map must be positive and rise from a0 to af, "
                                 f"got {g0:g} at a0 and {gf:g} at af")

    @property
    def names(self) -> tuple[str, ...]:
        """The coordinates of the prior, in order."""
        core = ("log_onset", "log_duration", "log_rise", "log_noise")
        return core + (("m",) if self.kind == "paris" else ()) + ("log_kappa",)

    def fraction(self, s, m, rise):
        """$u(s)$ for exponent `m` and rise $A$ = `rise` (both ignored when exponential)."""
        if self.kind == "exponential":
            return s
        p = 1.0 - m / 2.0
        if self.observe is None:
            return _paris_log_fraction(s, p * rise)
        r = float(np.log(self.af / self.a0))
        a = self.a0 * jnp.exp(r * _paris_log_fraction(s, p * r))
        g0, gf = self.observe(jnp.asarray(self.a0)), self.observe(jnp.asarray(self.af))
        return jnp.log(self.observe(a) / g0) / jnp.log(gf / g0)


def _paris_log_fraction(s, q):
    r"""$\ln(1 + \mathrm{expm1}(q)\,s) / q$, and its series $s + q s (1 - s)/2$ (error
    below 2e-10) for $|q| < 10^{-4}$, so that $q = 0$ (the exponential limit) has a value
    and a gradient. $q$ is clipped to $\pm 30$: below $-37$, expm1 rounds to $-1$ and
    $u(1)$ would be infinite (an exponent $m$ beyond any fitted Paris law)."""
    q = jnp.clip(q, -30.0, 30.0)
    small = jnp.abs(q) < 1e-4
    q_safe = jnp.where(small, 1.0, q)
    exact = jnp.log1p(jnp.expm1(q_safe) * s) / q_safe
    return jnp.where(small, s + 0.5 * q * s * (1.0 - s), exact)


def latent_path(t, *, onset, duration, rise, beta, m, propagation: Propagation,
                smoothing):
    """`(ln h, u)` of the latent path at times `t` (see the module docstring)."""
    x = smoothing * jax.nn.softplus((t - onset) / smoothing)
    s = jnp.minimum(x / duration, 1.0)
    u = propagation.fraction(s, m, rise)
    return beta + rise * u, u


def unpack(z, names):
    """Named physical values from a prior coordinate vector `z` (last axis)."""
    v = {n: z[..., i] for i, n in enumerate(names)}
    return {"onset": jnp.exp(v["log_onset"]), "duration": jnp.exp(v["log_duration"]),
            "rise": jnp.exp(v["log_rise"]), "noise": jnp.exp(v["log_noise"]),
            "m": v.get("m", 2.0), "kappa": jnp.exp(v["log_kappa"])}


@dataclasses.dataclass(frozen=True)
class TwoStagePrior:
    """Multivariate Normal prior of the coordinates `names` (`Propagation.names`), in the
    time unit of the data, and a Normal `(loc, scale)` of the healthy log level `beta`.
    `draws`: the population predictive draws it was moment-matched to, when it was.
    `propagation`: the shape it was drawn for, when known (`Population.prior_for` sets
    it): `run_two_stage` then takes it when given none and refuses another."""

    names: tuple[str, ...]
    mean: np.ndarray
    cov: np.ndarray
    beta: tuple[float, float] = (0.0, 0.5)
    draws: np.ndarray | None = None
    propagation: Propagation | None = None

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))  # a list compares unequal
        mean, cov = np.asarray(self.mean, float), np.asarray(self.cov, float)
        k = len(self.names)
        if mean.shape != (k,) or cov.shape != (k, k):
            raise ValueError(f"prior mean/cov must be ({k},)/({k}, {k}) for {self.names}, "
                             f"got {mean.shape}/{cov.shape}")
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
            raise ValueError("prior mean/cov contain NaN or inf")
        try:
            np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            raise ValueError("prior covariance is not positive definite") from None
        if len(self.beta) != 2 or not (np.all(np.isfinite(np.asarray(self.beta, float)))
                                       and self.beta[1] > 0):
            raise ValueError(f"beta prior must be a finite (loc, scale) with scale > 0, got "
                             f"{self.beta!r}")
        if self.propagation is not None and (not isinstance(self.propagation, Propagation)
                                             or self.propagation.names != tuple(self.names)):
            raise ValueError("the prior's propagation must be a Propagation over its names")

    def sample(self, key, n: int) -> dict:
        """`n` draws of the physical values (`onset`, `duration`, `rise`, `noise`, `m`,
        `kappa`) from the Normal; e.g. the prior-only RUL of a unit alive at `now` is
        `onset + duration - now` over the draws where it is positive."""
        check_key("key", key)
        z = jax.random.multivariate_normal(key, jnp.asarray(self.mean),
                                           jnp.asarray(self.cov), (n,))
        return {k: np.asarray(v) * np.ones(n) for k, v in unpack(z, self.names).items()}

    def summary(self) -> dict:
        """Per coordinate: mean and standard deviation."""
        sd = np.sqrt(np.diag(self.cov))
        return {n: {"mean": float(m), "sd": float(s)}
                for n, m, s in zip(self.names, self.mean, sd)}


def two_stage_model(t, y=None, *, prior: TwoStagePrior, propagation: Propagation,
                    smoothing: float, alive_at=None, now_fraction=None):
    """NumPyro model of one unit's log indicator `y` at times `t`. `alive_at`: a time
    the unit is known to run at (right censoring: its failure time lies beyond), as a
    smooth factor $\\ln\\sigma(10 (T_f - t_a)/w)$ that keeps a gradient.
    `now_fraction` `(lo, hi)`: the record was cut at `alive_at` by a rule that depends on
    the life, at a fraction of it uniform on `[lo, hi]` (an evaluation that truncates
    run-to-failure records): the factor $p(t_a \\mid T_f) = 1 / (T_f (hi - lo))$ on
    $lo \\le t_a / T_f \\le hi$, with the same smooth edges, replaces the censoring."""
    unit_model(t, y, None, jnp.asarray(prior.mean),
               jnp.asarray(np.linalg.cholesky(prior.cov)), *prior.beta, names=prior.names,
               propagation=propagation, smoothing=smoothing, alive_at=alive_at,
               now_fraction=now_fraction)


def unit_model(t, y, mask, mean, scale_tril, beta_loc, beta_scale, *, names, propagation,
               smoothing, alive_at=None, now_fraction=None):
    """`two_stage_model` on arrays, so that a batch of units can be traced as one: the
    prior's `mean` and `scale_tril`, `beta`'s Normal, and `mask` (None: every
    observation counts) over padded observations."""
    z = numpyro.sample("z", dist.MultivariateNormal(mean, scale_tril=scale_tril))
    beta = numpyro.sample("beta", dist.Normal(beta_loc, beta_scale))
    p = unpack(z, names)
    failure = numpyro.deterministic("failure_time", p["onset"] + p["duration"])
    if now_fraction is not None:
        lo, hi = now_fraction
        edges = jax.nn.log_sigmoid(10.0 * (hi * failure - alive_at) / smoothing)
        if lo > 0:
            edges = edges + jax.nn.log_sigmoid(10.0 * (alive_at - lo * failure) / smoothing)
        numpyro.factor("cut", edges - jnp.log(failure * (hi - lo)))
    elif alive_at is not None:  # -10 nats per smoothing width of failure before alive_at
        numpyro.factor("alive", jax.nn.log_sigmoid(10.0 * (failure - alive_at) / smoothing))
    mean_y, u = latent_path(t, onset=p["onset"], duration=p["duration"], rise=p["rise"],
                            beta=beta, m=p["m"], propagation=propagation,
                            smoothing=smoothing)
    scale = p["noise"] * (1.0 + p["kappa"] * u)
    noise = dist.StudentT(NU, mean_y, scale)
    numpyro.sample("obs", noise if mask is None else noise.mask(mask), obs=y)


@dataclasses.dataclass(frozen=True)
class TwoStagePosterior:
    """NUTS posterior of one unit.

    - `samples`: `onset`, `duration`, `rise`, `noise`, `m` (Paris shape only), `kappa`,
      `beta`, `failure_time` (time unit of the data), each `(chains * draws,)`.
    - `rul`: `failure_time - now`, clipped at 0 (every draw fails: unconditional).
    - `now`: the time the RUL counts from (the last observation unless given).
    - `summary`, `divergences`, `warnings`; `chain_log_density`: the mean log density of
      each chain, which shows a chain stuck in another mode (chains start from dispersed
      prior draws).
    """

    samples: dict
    rul: np.ndarray
    now: float
    summary: dict
    divergences: int
    warnings: list
    chain_log_density: list


def _check_series(t, h):
    """Times (the unit's age) strictly increasing and >= 0; the indicator finite, > 0."""
    return validate_measurements(t, h, names=("times", "indicator values (its log is "
                                                       "observed)"))


def pad_histories(series, length: int | None = None):
    """Histories `[(t, h), ...]` padded to one `length` (default: the longest): times
    `(units, length)` repeat each unit's last time, log values `ln h` are 0 where padded,
    and `mask` marks the observations. The population fit and the batched unit fits
    pass their models these."""
    length = max(t.size for t, _ in series) if length is None else length
    t = np.stack([np.pad(t, (0, length - t.size), mode="edge") for t, _ in series])
    y = np.stack([np.pad(np.log(h), (0, length - h.size)) for _, h in series])
    mask = np.stack([np.arange(length) < t.size for t, _ in series])
    return t, y, mask


def check_scales(t, h, now, prior, unit: str = "the unit") -> None:
    """Warn where the data and the prior seem to be in different units: a record 100x
    shorter or longer than the prior's median onset (times in hours against a prior in
    seconds), or a healthy log level 4 prior standard deviations from `prior.beta` (an
    indicator not normalised to its healthy level). Neither is an error: a new unit can
    be young, and a unit can start worn."""
    onset = float(np.exp(prior.mean[prior.names.index("log_onset")]))
    age = float(now)
    ratio = onset / age if age > 0 else 1.0  # a unit observed only at age 0: no scale
    if not 0.01 <= ratio <= 100:
        warnings.warn(f"{unit}: the prior's median onset ({onset:.4g}) is {ratio:.3g}x the "
                      f"record's age ({float(now):.4g}): are the times in the prior's unit?",
                      UserWarning, stacklevel=3)
    healthy = float(np.median(np.log(h[: max(1, h.size // 2)])))
    loc, scale = prior.beta
    if abs(healthy - loc) > 4 * scale:
        warnings.warn(f"{unit}: the indicator's healthy level is {np.exp(healthy):.3g}, "
                      f"{abs(healthy - loc) / scale:.1f} prior standard deviations from the "
                      f"prior's {np.exp(loc):.3g}: is it normalised to its healthy level "
                      f"(jb.normalise_to_healthy)?", UserWarning, stacklevel=3)


def check_now_fraction(now_fraction, alive: bool):
    """`(lo, hi)` as floats with 0 <= lo < hi <= 1 (or None); a cut needs `alive`."""
    if now_fraction is None:
        return None
    lo, hi = (float(v) for v in now_fraction)
    if not 0 <= lo < hi <= 1:
        raise ValueError(f"now_fraction must be (lo, hi) with 0 <= lo < hi <= 1, got "
                         f"{now_fraction!r}")
    if not alive:
        raise ValueError("now_fraction describes a unit cut while alive: alive=False "
                         "contradicts it")
    return lo, hi


def shape_key(propagation: Propagation) -> tuple:
    """What makes two shapes the same: kind, map (by identity) and spall sizes."""
    return (propagation.kind, id(propagation.observe), propagation.a0, propagation.af)


def resolve_propagation(propagation, priors) -> Propagation:
    """The shape a run uses: `propagation`, or when None the one the `priors` were drawn
    for (else the exponential); refused where it is not a `Propagation`, differs from
    the priors' own or does not span their coordinates."""
    own = {shape_key(p.propagation): p.propagation for p in priors
           if p.propagation is not None}
    if propagation is None:
        if len(own) > 1:
            raise ValueError("the priors were drawn for different propagations: run the "
                             "units of each apart")
        propagation = next(iter(own.values()), Propagation())
    elif not isinstance(propagation, Propagation):
        raise ValueError(f"propagation must be a jb.Propagation, got "
                         f"{type(propagation).__name__} {propagation!r}")
    elif any(k != shape_key(propagation) for k in own):
        raise ValueError("the prior was drawn for another propagation: pass "
                         "propagation=population.propagation_for(condition), or leave it out")
    for p in priors:
        if p.names != propagation.names:
            hint = ("propagation=jb.Propagation('paris') (or the prior's own shape, "
                    "population.propagation_for(condition))" if "m" in p.names else
                    "the shape the prior was made for "
                    "(population.propagation_for(condition))")
            raise ValueError(f"the prior is over {p.names}, the {propagation.kind!r} "
                             f"propagation over {propagation.names}: pass {hint}")
    return propagation


def run_two_stage(t, h, *, prior: TwoStagePrior, key,
                  propagation: Propagation | None = None, now: float | None = None,
                  alive: bool = True, num_samples: int = 1000, num_warmup: int = 1000,
                  num_chains: int = 4, smoothing: float | None = None,
                  target_accept: float = 0.99, max_tree_depth: int = 10,
                  progress: bool = False, chain_method: str = "vectorized",
                  now_fraction: tuple[float, float] | None = None,
                  onset_cells: int | None = None) -> TwoStagePosterior:
    """NUTS posterior and RUL of one unit with indicator `h` (normalised to its healthy
    level, > 0) at times `t`. `propagation`: the shape of the rise (default: the one the
    prior was drawn for, else exponential). `now` (default `t[-1]`): the time the RUL
    counts from, e.g. the last snapshot when `t` are block times. `alive`: the unit still
    runs at `now` (a test that goes on), so its failure lies beyond (right censoring).
    Chains start from independent prior draws; warns when r-hat > 1.01, effective
    samples < 100, on divergences, or when the chains' mean log densities differ by more
    than 2 nats (a missed mode). `target_accept` is 0.99 by default: at 0.9, NUTS
    diverged on 8 of the 11 FEMTO test bearings and on 152-162 of 200 synthetic
    histories in each coverage analysis; at 0.99 on none of the 11 and on 0-6 of 200
    (17 of 144 FEMTO leave-one-out cases still did), the FEMTO study taking 59 min
    against 42 (the run of 2026-12-24; in that of 2026-12-25, one transition of one test
    bearing diverged). `chain_method`: `"vectorized"` (default),
    `"parallel"` (a chain per device) or `"sequential"`, as NumPyro runs them.

    `now_fraction` `(lo, hi)`: where `now` is not independent of the unit's life, because
    the record was cut at a fraction of it uniform on `[lo, hi]` (a benchmark that
    truncates run-to-failure records; `experiments/rul_coverage.py` draws histories so):
    the likelihood of a cut at `now` given the failure time, `1 / (T_f (hi - lo))` there,
    replaces the censoring (`alive` must be True). Without it such records are
    predicted late: the censoring alone treats `now` as independent of the life.
    `(0, 1)`: a cut at a uniformly random point of the life.

    `onset_cells`: after each NUTS transition, a grid move of the onset, as in
    `run_two_stage_batch` (which then runs the unit: its chains are vectorised, with no
    progress bar). None (default): NUTS alone."""
    t, h = _check_series(t, h)
    check_key("key", key)
    if not isinstance(prior, TwoStagePrior):
        raise ValueError(f"prior must be a TwoStagePrior, got {type(prior).__name__}")
    propagation = resolve_propagation(propagation, [prior])
    check_nuts_settings(target_accept=target_accept, num_samples=num_samples,
                        num_warmup=num_warmup, num_chains=num_chains,
                        max_tree_depth=max_tree_depth)
    now = float(t[-1]) if now is None else float(now)
    if not np.isfinite(now):
        raise ValueError(f"now must be finite, got {now:g}")
    if not now >= t[-1]:
        raise ValueError(f"now = {now:g} lies before the last observation ({t[-1]:g})")
    w = float(np.median(np.diff(t))) / 2 if smoothing is None else float(smoothing)
    if not (np.isfinite(w) and w > 0):
        raise ValueError(f"smoothing must be finite and > 0, got {w}")
    now_fraction = check_now_fraction(now_fraction, alive)
    if onset_cells is not None:  # the batch checks the scales (the same warnings)
        from ._two_stage_batch import run_two_stage_batch  # it imports this module

        if progress or check_chain_method(chain_method) != "vectorized":
            raise ValueError("onset_cells runs the chains vectorised, without a progress "
                             "bar: pass progress=False and chain_method='vectorized'")
        post = run_two_stage_batch([t], [h], prior=prior, key=key, propagation=propagation,
                                   nows=now, alive=alive, num_samples=num_samples,
                                   num_warmup=num_warmup, num_chains=num_chains,
                                   smoothing=w, target_accept=target_accept,
                                   max_tree_depth=max_tree_depth, now_fraction=now_fraction,
                                   onset_cells=onset_cells)[0]
        for note in post.warnings:
            warnings.warn(f"NUTS diagnostics: {note}", RuntimeWarning, stacklevel=2)
        return post
    check_scales(t, h, now, prior)
    kernel = NUTS(two_stage_model, target_accept_prob=target_accept, dense_mass=True,
                  max_tree_depth=max_tree_depth, init_strategy=init_to_sample)
    mcmc = MCMC(kernel, num_warmup=num_warmup, num_samples=num_samples,
                num_chains=num_chains, chain_method=check_chain_method(chain_method),
                progress_bar=progress)
    mcmc.run(key, jnp.asarray(t), jnp.asarray(np.log(h)), prior=prior,
             propagation=propagation, smoothing=w, alive_at=now if alive else None,
             now_fraction=now_fraction, extra_fields=("diverging", "potential_energy"))
    return _posterior(mcmc, prior.names, now)


def _posterior(mcmc, names, now):
    grouped = mcmc.get_samples(group_by_chain=True)
    extra = mcmc.get_extra_fields(group_by_chain=True)
    post = summarise(grouped["z"], grouped["beta"], extra["diverging"],
                     extra["potential_energy"], names, now)
    for note in post.warnings:
        warnings.warn(f"NUTS diagnostics: {note}", RuntimeWarning, stacklevel=3)
    return post


def summarise(z, beta, diverging, potential_energy, names, now) -> TwoStagePosterior:
    """A `TwoStagePosterior` from draws grouped by chain: `z` `(chains, draws, k)`,
    `beta`, `diverging`, `potential_energy` `(chains, draws)`; its `warnings` list the
    NUTS diagnostics (none are issued here)."""
    z = np.asarray(z, dtype=np.float64)  # float32 draws without x64: one dtype for all
    p = {k: np.asarray(v, dtype=np.float64) * np.ones(z.shape[:2])
         for k, v in unpack(z, names).items()}
    if "m" not in names:  # the exponential shape: m = 2 is not a parameter
        del p["m"]
    p["beta"] = np.asarray(beta, dtype=np.float64)
    p["failure_time"] = p["onset"] + p["duration"]
    stats = summary(p, group_by_chain=True)
    stats = {n: {k: float(v) for k, v in stats[n].items()} for n in p}
    divergences = int(np.sum(np.asarray(diverging)))
    chain_lp = (-np.asarray(potential_energy).mean(axis=1)).tolist()
    notes = nuts_notes(stats, divergences)
    if len(chain_lp) > 1 and max(chain_lp) - min(chain_lp) > 2.0:
        notes.append(f"chains' mean log densities differ by {max(chain_lp) - min(chain_lp):.1f}"
                     " nats: a chain sits in another mode")
    flat = {k: v.reshape(-1) for k, v in p.items()}
    rul = np.maximum(flat["failure_time"] - now, 0.0)
    return TwoStagePosterior(flat, rul, now, stats, divergences, notes, chain_lp)
