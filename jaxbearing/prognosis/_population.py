r"""A population of run-to-failure units: one hierarchical two-stage model (NumPyro)
whose posterior predictive is the prior of a new unit (`two_stage_model`).

Unit $i$ failed at its last observation $E_i$. Its onset $\tau_i$ and propagation time
$D_i$ split that life, $\tau_i + D_i = E_i$: the sampled parameter is the propagation
share $f_i \sim \mathcal U(0, 1)$, $D_i = f_i E_i$, and the population density of
$(\ln\tau_i, \ln D_i)$ enters as a factor with the constraint's Jacobian,
$\ln p(\ln\tau_i) + \ln p(\ln D_i) - \ln D_i - \ln(1 - f_i)$ (so the factor integrates
over $f_i$ to the density of the observed life $E_i$, which informs the population).

Partial pooling (non-centred): $\ln A_i$, $\ln\sigma_i$ and, for the Paris shape, $m_i$
are Normal around population means with inferred spreads; $\beta_i \sim \mathcal
N(0, 0.5^2)$; $\kappa$ is shared. Operating conditions shift the means of $\ln\tau$ and
$\ln D$: $\mu + s_c \delta_c$, $\delta_c \sim \mathcal N(0, 1)$, $s_c \sim$
HalfNormal(0.5), so two units of a condition inform it without deciding it.

Hyperpriors are weakly informative, on the data's own scale: the mean of $\ln\tau$ is
$\mathcal N(\ln \tilde E, 1.5^2)$ and that of $\ln D$ is $\mathcal N(\ln(0.1 \tilde E),
1.5^2)$ with $\tilde E$ the median life; spreads HalfNormal(1) (0.5 for $\ln A$ and
$\ln\sigma$); the mean of $\ln A$ is $\mathcal N(0, 1)$, of $\ln\sigma$
$\mathcal N(\ln 0.05, 1)$, of $m$ $\mathcal N(2, 1.5^2)$.

`propagation` is one `Propagation` for every unit, or one per condition (a mapping from
condition label to `Propagation`, all of one kind): e.g. the Paris law through each
operating condition's own physics-linked indicator, whose simulated RMS-versus-spall
curve depends on the speed and load. `Population.propagation_for(condition)` gives a
unit of that condition its own.

The sampler: NUTS moves every latent value but the units' propagation shares; each
share is moved by Metropolis-within-Gibbs (`share_update`: an independence proposal
from the unit's conditional density evaluated on a grid of logit f, then a local
random-walk step), so that a unit whose onset has two distant modes (an abrupt late
rise, or a slow one from early on) is sampled in both. Chains start from prior draws.

`Population.prior_for(condition)` draws the predictive of a new unit (hyperparameters
from the posterior, then a unit from them) and moment-matches a multivariate Normal to
it: a Normal summary of a heavier-tailed mixture, kept with its draws.
"""

import dataclasses
import functools
import warnings
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
from numpyro.diagnostics import effective_sample_size, summary
from numpyro.infer import MCMC, NUTS, HMCGibbs, init_to_median, init_to_sample

from .._checks import check_cells, check_chain_method, check_key, check_nuts_settings
from ._grid_move import grid_independence_step, metropolis
from ._paris_bayes import nuts_notes
from ._two_stage import (
    NU,
    Propagation,
    TwoStagePrior,
    _check_series,
    latent_path,
    pad_histories,
)


def population_model(t, y, mask, ends, condition, n_conditions, *,
                     propagation, smoothing: float, median_life: float):
    """NumPyro model of padded unit histories `t`, `y` `(units, K)` (`mask` marks the
    observations), lives `ends` and condition indices `condition` `(units,)`.
    `propagation`: one `Propagation`, or a tuple of one per condition index."""
    n = ends.shape[0]
    shapes = _shapes(propagation, n_conditions)
    paris = shapes[0].kind == "paris"
    z = {
        "mu_onset": numpyro.sample("mu_onset", dist.Normal(np.log(median_life), 1.5)),
        "sd_onset": numpyro.sample("sd_onset", dist.HalfNormal(1.0)),
        "mu_duration": numpyro.sample("mu_duration",
                                      dist.Normal(np.log(0.1 * median_life), 1.5)),
        "sd_duration": numpyro.sample("sd_duration", dist.HalfNormal(1.0)),
        "sd_condition": numpyro.sample("sd_condition", dist.HalfNormal(0.5)),
        "condition_offset": numpyro.sample(
            "condition_offset", dist.Normal(0.0, 1.0).expand([n_conditions, 2]).to_event(2)),
        "mu_rise": numpyro.sample("mu_rise", dist.Normal(0.0, 1.0)),
        "sd_rise": numpyro.sample("sd_rise", dist.HalfNormal(0.5)),
        "mu_noise": numpyro.sample("mu_noise", dist.Normal(np.log(0.05), 1.0)),
        "sd_noise": numpyro.sample("sd_noise", dist.HalfNormal(0.5)),
        "log_kappa": numpyro.sample("log_kappa", dist.Normal(0.0, 1.5)),
    }
    if paris:
        z["mu_m"] = numpyro.sample("mu_m", dist.Normal(2.0, 1.5))
        z["sd_m"] = numpyro.sample("sd_m", dist.HalfNormal(1.0))

    f = numpyro.sample("share", dist.Uniform(0.0, 1.0).expand([n]).to_event(1))
    z["eps"] = numpyro.sample("eps", dist.Normal(0.0, 1.0).expand([n, 3]).to_event(2))
    z["beta"] = numpyro.sample("beta", dist.Normal(0.0, 0.5).expand([n]).to_event(1))
    split, mean, scale, values = _unit_terms(f, z, t, ends, condition, shapes=shapes,
                                             smoothing=smoothing)
    numpyro.factor("life_split", jnp.sum(split))
    for name in ("onset", "duration", "rise", "noise", "m"):
        numpyro.deterministic(name, values[name])
    numpyro.sample("obs", dist.StudentT(NU, mean, scale).mask(mask).to_event(2), obs=y)


def _shapes(propagation, n_conditions):
    shapes = propagation if isinstance(propagation, tuple) else (propagation,)
    if len(shapes) not in (1, n_conditions):  # lax.switch would clamp the index
        raise ValueError(f"need 1 or {n_conditions} propagations, got {len(shapes)}")
    return shapes


def _unit_terms(f, z, t, ends, condition, *, shapes, smoothing):
    """The terms of the population density that involve the units' shares `f` `(units,)`,
    given every other latent value `z` (by site name): each unit's life-split factor
    `(units,)`, the mean and scale of its observations `(units, K)`, and its named
    values (`onset`, `duration`, `rise`, `noise`, `m`, `beta`)."""
    split, v = _unit_values(f, z, ends, condition)
    path = functools.partial(_path, shapes=shapes, smoothing=smoothing)
    mean, u = jax.vmap(path)(t, condition, v["onset"], v["duration"], v["rise"], v["beta"],
                             v["m"])
    scale = v["noise"][:, None] * (1.0 + jnp.exp(z["log_kappa"]) * u)
    return split, mean, scale, v


def _path(t, condition, onset, duration, rise, beta, m, *, shapes, smoothing):
    """`latent_path` of one unit (or one observation) under its condition's shape."""
    branches = [lambda shape=shape: latent_path(
        t, onset=onset, duration=duration, rise=rise, beta=beta, m=m, propagation=shape,
        smoothing=smoothing) for shape in shapes]
    return branches[0]() if len(shapes) == 1 else jax.lax.switch(condition, branches)


def _unit_values(f, z, ends, condition):
    """Each unit's life-split factor `(units,)` and named values from its share `f`."""
    n = ends.shape[0]
    delta, sd_c, eps = jnp.asarray(z["condition_offset"]), z["sd_condition"], z["eps"]
    duration = f * ends
    onset = ends - duration
    log_on, log_du = jnp.log(onset), jnp.log(duration)
    split = (dist.Normal(z["mu_onset"] + sd_c * delta[condition, 0],
                         z["sd_onset"]).log_prob(log_on)
             + dist.Normal(z["mu_duration"] + sd_c * delta[condition, 1],
                           z["sd_duration"]).log_prob(log_du)
             - log_du - jnp.log1p(-f))
    rise = jnp.exp(z["mu_rise"] + z["sd_rise"] * eps[:, 0])
    noise = jnp.exp(z["mu_noise"] + z["sd_noise"] * eps[:, 1])
    m = z["mu_m"] + z["sd_m"] * eps[:, 2] if "mu_m" in z else 2.0 * jnp.ones(n)
    return split, {"onset": onset, "duration": duration, "rise": rise, "noise": noise, "m": m,
                   "beta": jnp.asarray(z["beta"])}


def flat_data(t, y, mask, ends, condition):
    """The observations of padded histories `(units, K)` as one flat list, for
    `share_update`: `(times, log values, unit index)` of the observed entries (no
    padding to evaluate), then `ends` and `condition`."""
    t, y, mask = (np.asarray(a) for a in (t, y, mask))
    unit = np.nonzero(mask)[0]
    return t[mask], y[mask], unit, np.asarray(ends), np.asarray(condition)


INITS = {"prior": init_to_sample, "median": init_to_median(num_samples=15)}
SHARE_LOGIT_RANGE = 12.0  # the share moves cover logit(f) in [-12, 12]: f in [6e-6, 1 - 6e-6]


def share_update(rng_key, gibbs_sites, hmc_sites, *, data, cells: int, shapes, smoothing):
    r"""One Metropolis-within-Gibbs update of every unit's propagation share (a
    `numpyro.infer.HMCGibbs` update; NUTS moves the rest). It leaves the population
    density restricted to $|\mathrm{logit} f| \le$ `SHARE_LOGIT_RANGE` invariant (the
    mass cut off is negligible: the density at logit f = -12 lies e^-29 below the mode of
    an abrupt failure sampled every 10 s); the units' shares are independent given the
    rest, so each unit is updated on its own, all at once.

    Each unit's $v = \mathrm{logit} f$ is proposed from its conditional density given
    the other latent values, tabulated on `cells` equal cells of
    $|v| \le$ `SHARE_LOGIT_RANGE` (`grid_independence_step`), so that a unit's share can
    jump between distant modes of its onset in one step, which NUTS, moving continuously,
    does not do. A share outside the covered range (only a start can be) is moved into it
    unconditionally: a one-off entry, after which the chain stays inside. A random-walk
    Metropolis step of a quarter cell follows."""
    t, y, unit, ends, condition = data  # `flat_data`
    n = ends.shape[0]
    path = jax.vmap(functools.partial(_path, shapes=shapes, smoothing=smoothing))
    half = SHARE_LOGIT_RANGE

    def log_conditional(v):  # (units,) log density of each unit's logit share
        split, p = _unit_values(jax.nn.sigmoid(v), hmc_sites, ends, condition)
        mean, u = path(t, condition[unit], *(p[k][unit] for k in
                                              ("onset", "duration", "rise", "beta", "m")))
        scale = p["noise"][unit] * (1.0 + jnp.exp(hmc_sites["log_kappa"]) * u)
        obs = jax.ops.segment_sum(dist.StudentT(NU, mean, scale).log_prob(y), unit,
                                  num_segments=n)
        return split + obs + jax.nn.log_sigmoid(v) + jax.nn.log_sigmoid(-v)

    v_old = jnp.log(gibbs_sites["share"]) - jnp.log1p(-gibbs_sites["share"])
    v = grid_independence_step(rng_key, log_conditional, v_old, -half, half, cells,
                               outside="enter")
    # Then a local random-walk step (a quarter cell): a peak narrower than a cell, which
    # the piecewise-constant proposal seldom leaves, still moves.
    # Its keys split the step above's acceptance key (the third of rng_key), as before
    # the move moved to _grid_move: the draws stay bit for bit the same.
    k_step, k_accept = jax.random.split(jax.random.split(rng_key, 3)[2])
    width = 2.0 * half / cells
    v_step = v + 0.25 * width * jax.random.normal(k_step, (n,))
    log_ratio = jnp.where(jnp.abs(v_step) <= half,
                          log_conditional(v_step) - log_conditional(v), -jnp.inf)
    return {"share": jax.nn.sigmoid(metropolis(k_accept, v, v_step, log_ratio))}


@dataclasses.dataclass(frozen=True)
class Population:
    """Posterior of the population model.

    - `samples`: hyperparameters and per-unit values (`onset`, `duration`, `rise`,
      `noise`, `m`, `beta`, `share`: `(draws, units)`), chains flattened.
    - `units`, `conditions`: the units' names and the condition labels (in the order of
      `condition_offset`); `lives`: each unit's life.
    - `summary` (hyperparameters), `divergences`, `warnings`; `chain_log_density`:
      each chain's mean log density, in the sampler's coordinates (chains more than 2
      nats and six standard errors apart sit in different modes: a warning says so). Not
      comparable across samplers: with share moves the shares' logit Jacobian,
      sum ln f(1 - f), is not in it (8 to 17 nats for FEMTO's six units). With
      the default dispersed starts and share moves, a mode of a unit's onset that one
      chain misses shows in its share's r-hat; with `init="median"` and
      `share_cells=None` a mode that all chains miss stays unseen.
    - `propagation`: the shape of the rise (the first condition's where each condition
      has its own: `by_condition`, and `propagation_for`).
    """

    propagation: Propagation
    samples: dict
    units: tuple
    conditions: tuple
    lives: np.ndarray
    summary: dict
    divergences: int
    warnings: list
    by_condition: dict | None = None
    chain_log_density: tuple = ()

    def propagation_for(self, condition) -> Propagation:
        """The shape of the rise of a unit under `condition` (the population's one
        shape, or that condition's own)."""
        if self.by_condition is None:
            return self.propagation
        if condition not in self.by_condition:
            raise ValueError(f"condition {condition!r} has no propagation of its own "
                             f"(have {tuple(self.by_condition)}); for a unit under a new "
                             "condition choose one (e.g. the nearest condition's) and pass "
                             "it to run_two_stage")
        return self.by_condition[condition]

    def prior_for(self, condition=None, *, key, draws_per_sample: int = 4,
                  beta: tuple[float, float] = (0.0, 0.5)) -> TwoStagePrior:
        """The population predictive of a new unit under `condition` (one of
        `conditions`, or None for a condition not among them: a new offset is drawn),
        moment-matched to a multivariate Normal over `propagation.names`. The draws are
        kept (`TwoStagePrior.draws`): the predictive is a heavier-tailed mixture than the
        Normal, whose tails set the RUL of a unit that is still flat. The prior records
        the condition's propagation (`TwoStagePrior.propagation`; none for a new
        condition when each condition has its own), which `run_two_stage` then uses."""
        check_key("key", key)
        if (isinstance(draws_per_sample, bool) or not isinstance(draws_per_sample, int)
                or draws_per_sample < 1):
            raise ValueError(f"draws_per_sample must be an integer >= 1, got "
                             f"{draws_per_sample!r}")
        if condition is not None and condition not in self.conditions:
            raise ValueError(f"condition {condition!r} is not among the population's "
                             f"{self.conditions}; pass None for a new condition")
        s = self.samples
        n = s["mu_onset"].shape[0] * draws_per_sample
        k1, k2 = jax.random.split(key)
        e = np.asarray(jax.random.normal(k1, (n, 5)))
        rep = lambda name: np.repeat(np.asarray(s[name]), draws_per_sample, axis=0)  # noqa: E731
        if condition in self.conditions:
            delta = rep("condition_offset")[:, self.conditions.index(condition), :]
        else:
            delta = np.asarray(jax.random.normal(k2, (n, 2)))
        sd_c = rep("sd_condition")[:, None]
        cols = {
            "log_onset": rep("mu_onset") + sd_c[:, 0] * delta[:, 0] + rep("sd_onset") * e[:, 0],
            "log_duration": (rep("mu_duration") + sd_c[:, 0] * delta[:, 1]
                             + rep("sd_duration") * e[:, 1]),
            "log_rise": rep("mu_rise") + rep("sd_rise") * e[:, 2],
            "log_noise": rep("mu_noise") + rep("sd_noise") * e[:, 3],
            "log_kappa": rep("log_kappa"),
        }
        if self.propagation.kind == "paris":
            cols["m"] = rep("mu_m") + rep("sd_m") * e[:, 4]
        names = self.propagation.names
        x = np.stack([cols[c] for c in names], axis=1)
        cov = np.cov(x, rowvar=False) + 1e-9 * np.eye(len(names))
        shape = (self.propagation_for(condition)
                 if condition is not None or self.by_condition is None else None)
        return TwoStagePrior(names, x.mean(axis=0), cov, beta, draws=x, propagation=shape)


def fit_population(times, indicators, conditions, *, key, units=None,
                   propagation=Propagation(), num_samples: int = 1000,
                   num_warmup: int = 1000, num_chains: int = 4, smoothing: float | None = None,
                   target_accept: float = 0.95, max_tree_depth: int = 10,
                   progress: bool = False, chain_method: str = "vectorized",
                   share_cells: int | None = 512, init: str = "prior") -> Population:
    """Posterior of the population model from run-to-failure units: `times[i]`,
    `indicators[i]` (normalised to the unit's healthy level, > 0; the last observation
    is the failure) and `conditions[i]` (any hashable label). `propagation`: one
    `Propagation`, or a mapping from every condition label to its own (one kind: only the
    map and the spall sizes differ; the Paris exponent's population, `mu_m` and `sd_m`,
    is shared by all conditions, and its Normal(2, 1.5) hyperprior does not keep m > 0).
    `target_accept` 0.95 (the unit fits' default became 0.99 on 2026-12-24 after their
    divergences; the population's setting was not re-examined). `chain_method`:
    `"vectorized"` (default), `"parallel"` (a chain per device) or `"sequential"`.

    The sampler: NUTS for every latent value but the units' propagation shares, which
    `share_update` moves (Metropolis-within-Gibbs, `numpyro.infer.HMCGibbs`) with a
    proposal over `share_cells` cells of logit f in [-12, 12], so that a unit's onset can
    jump between modes (a mode much narrower than a cell, 24 / `share_cells` in logit f,
    is proposed into less often than its mass asks, and is then joined slowly);
    `share_cells=None`: NUTS for all (the sampler before 2026-12-25, whose chains could
    stay in different modes of one unit's onset, or all miss one). `init`: `"prior"`
    (each chain starts from its own prior draw: dispersed, so r-hat can see chains in
    different modes) or `"median"` (NUTS's sites start near the prior median, as before
    2026-12-25; with share moves on, the shares still start from a prior draw).
    `share_cells` must be >= 32. On a CPU a call takes about a minute even with few
    draws: most of it compiles the sampler for the data's shape."""
    check_key("key", key)
    check_nuts_settings(target_accept=target_accept, num_samples=num_samples,
                        num_warmup=num_warmup, num_chains=num_chains,
                        max_tree_depth=max_tree_depth)
    check_cells("share_cells", share_cells, 32, "fewer cells miss modes narrower than a cell")
    if init not in INITS:
        raise ValueError(f"init must be one of {tuple(INITS)}, got {init!r}")
    n = len(times)
    if n < 2 or len(indicators) != n or len(conditions) != n:
        raise ValueError(f"need >= 2 units with one times, indicator and condition each, got "
                         f"{len(times)}, {len(indicators)}, {len(conditions)}")
    if units is not None and len(units) != n:
        raise ValueError(f"units must name each of the {n} units, got {len(units)} names")
    series = [_check_series(t, h) for t, h in zip(times, indicators)]
    for i, (_, h) in enumerate(series):
        rise = float(h[-1] / np.median(h[: max(1, h.size // 2)]))
        if rise < 1.5:
            name = units[i] if units is not None else f"unit{i}"
            warnings.warn(f"{name} ends at {rise:.2f}x its healthy level (the median of its "
                          "first half): fit_population takes each unit's last observation "
                          "as its failure; a unit that did not fail does not belong here",
                          UserWarning, stacklevel=2)
    labels = tuple(dict.fromkeys(conditions))
    t_pad, y_pad, mask = pad_histories(series)
    ends = np.array([t[-1] for t, _ in series])
    if smoothing is None:
        smoothing = float(np.median(np.concatenate([np.diff(t) for t, _ in series]))) / 2
    if not (np.isfinite(smoothing) and smoothing > 0):
        raise ValueError(f"smoothing must be finite and > 0, got {smoothing!r}")
    cond = np.array([labels.index(c) for c in conditions])
    by_condition, shapes = None, propagation
    if not isinstance(propagation, Propagation):
        if not isinstance(propagation, Mapping):
            raise ValueError(f"propagation must be a Propagation or a mapping from "
                             f"condition to Propagation, got {type(propagation).__name__}")
        by_condition = dict(propagation)
        missing = [c for c in labels if c not in by_condition]
        if missing:
            raise ValueError(f"propagation maps no shape to the conditions {missing} "
                             f"(have {list(by_condition)})")
        wrong = [c for c, p in by_condition.items() if not isinstance(p, Propagation)]
        if wrong:
            raise ValueError(f"propagation of conditions {wrong} is not a Propagation")
        if len({p.kind for p in by_condition.values()}) != 1:
            raise ValueError("the conditions' propagations must share one kind")
        shapes = tuple(by_condition[c] for c in labels)
        propagation = shapes[0]
    data = tuple(jnp.asarray(a) for a in (t_pad, y_pad, mask, ends, cond))
    kernel = NUTS(population_model, target_accept_prob=target_accept,
                  max_tree_depth=max_tree_depth, init_strategy=INITS[init])
    fields = ("diverging", "potential_energy")
    if share_cells is not None:
        flat = tuple(jnp.asarray(a) for a in flat_data(t_pad, y_pad, mask, ends, cond))
        kernel = HMCGibbs(kernel, gibbs_fn=functools.partial(
            share_update, data=flat, cells=share_cells,
            shapes=_shapes(shapes, len(labels)), smoothing=smoothing), gibbs_sites=["share"])
        fields = ("hmc_state.diverging", "hmc_state.potential_energy")
    method = check_chain_method(chain_method)
    if share_cells is not None and method == "vectorized":
        method = jax.vmap  # HMCGibbs takes one key per chain: vmapped chains instead
    mcmc = MCMC(kernel, num_warmup=num_warmup, num_samples=num_samples,
                num_chains=num_chains, chain_method=method, progress_bar=progress)
    with warnings.catch_warnings():
        # vmapped chains: NumPyro's sample loop asks XLA to reuse a buffer that a vmapped
        # loop cannot give; XLA copies it instead and says so (harmless)
        warnings.filterwarnings("ignore", message="Some donated buffers were not usable")
        mcmc.run(key, *data, len(labels), propagation=shapes,
                 smoothing=smoothing, median_life=float(np.median(ends)), extra_fields=fields)
    grouped = {k: np.asarray(v) for k, v in mcmc.get_samples(group_by_chain=True).items()}
    hyper = [k for k in grouped if k.startswith(("mu_", "sd_")) or k == "log_kappa"]
    stats = summary({k: grouped[k] for k in hyper}, group_by_chain=True)
    stats = {k: {q: float(v) for q, v in stats[k].items()} for k in hyper}
    divergences = int(np.sum(np.asarray(mcmc.get_extra_fields()[fields[0]])))
    # r-hat, effective samples (the divergences below); with one condition its spread
    # sd_condition only scales the one offset, which the data cannot tell apart: its
    # draws are the prior's, and their r-hat says nothing about the fit
    checked = {k: v for k, v in stats.items() if len(labels) > 1 or k != "sd_condition"}
    notes = nuts_notes(checked, 0)
    unit_stats = summary({"share": grouped["share"]}, group_by_chain=True)["share"]
    r_units = np.asarray(unit_stats["r_hat"])
    if np.max(r_units) > 1.01:  # a unit whose onset the chains place differently
        worst = int(np.argmax(r_units))
        name = units[worst] if units is not None else f"unit{worst}"
        notes.append(f"r_hat of {name}'s propagation share is {r_units[worst]:.4f} (> 1.01): "
                     "the chains place its onset differently (too few draws, or a second "
                     "mode that persists with more)")
    if divergences:
        notes.append(f"{divergences} divergent transitions")
    # Chains whose mean log densities differ by more than 2 nats and by more than six
    # Monte Carlo standard errors of a chain's mean (the density of ~40 coordinates
    # spreads over several nats, so 2 nats alone would flag chance) sit in other modes.
    lp = -np.asarray(mcmc.get_extra_fields(group_by_chain=True)[fields[1]])
    chain_lp = tuple(float(v) for v in lp.mean(axis=1))
    if len(chain_lp) > 1:
        ess = max(float(effective_sample_size(lp)), 1.0)
        se = float(np.mean(lp.std(axis=1))) / np.sqrt(ess / len(chain_lp))
        spread = max(chain_lp) - min(chain_lp)
        if spread > max(2.0, 6.0 * se):
            notes.append(f"chains' mean log densities differ by {spread:.1f} nats "
                         f"({spread / se:.0f} standard errors): a chain sits in another mode")
    if notes:  # what to do, once
        notes.append("more draws (num_warmup, num_samples) or chains settle notes of short "
                     "chains; the chains' log densities and the units' shares per chain "
                     "(samples['share']) show a mode")
    for note in notes:
        warnings.warn(f"NUTS diagnostics (population): {note}", RuntimeWarning,
                      stacklevel=2)
    flat = {k: v.reshape((-1,) + v.shape[2:]) for k, v in grouped.items()}
    names = tuple(units) if units is not None else tuple(f"unit{i}" for i in range(n))
    return Population(propagation, flat, names, labels, ends, stats, divergences, notes,
                      by_condition, chain_lp)
