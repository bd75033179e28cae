"""Remaining useful life from posterior samples, and prognostic metrics (Saxena 2010)."""

import jax
import jax.numpy as jnp
import numpy as np

from .._checks import check_finite, check_key, check_nonnegative, check_positive
from .._custom_types import Key
from ._paris import paris_crack, paris_cycles_to
from ._paris_bayes import lognormal_params


MAX_GRID = 1_000_000  # grid points of a noisy-path RUL (memory: see `rul_samples`)
CHUNK_POINTS = 5_000_000  # path points evaluated at once (~250 MB of float64 temporaries)


def rul_samples(samples: dict, current_cycle: float, threshold: float, dsigma: float, *,
                key: Key | None = None, noise: bool = True, horizon: float | None = None,
                step: float = 1.0, observe=None, max_grid: int = MAX_GRID):
    """RUL (cycles) per posterior sample: $N_{EOL} - N_{now}$, with `threshold` the
    damage size at failure.

    Without `noise`, $N_{EOL}$ is the exact threshold crossing of the noise-free path
    (`paris_cycles_to`), and 0 for a sample whose path has passed `threshold` already.
    With `noise` (the tutorial's choice), each sample's predicted
    path on a grid of `step` cycles is perturbed by its own lognormal measurement noise
    and $N_{EOL}$ is its first crossing (linear interpolation); `horizon` bounds the grid
    (default: 3x the noise-free RUL's 99th percentile). Paths that never cross within it
    return `inf`. With `observe` (the model's damage -> indicator map $g$), the noisy
    indicator path $g(a)$ is compared with $g$(`threshold`), each sample with its own
    inferred `background` when the samples have one.

    Memory is bounded: the grid holds at most `max_grid` points (the default horizon is
    cut there, and paths that have not crossed by then return `inf`; an explicit
    `horizon / step` beyond it is a `ValueError`), and samples are processed in chunks of
    `CHUNK_POINTS` path points.
    """
    missing = [k for k in ("m", "log_c", "s", "a0") if k not in samples]
    if missing:
        raise ValueError(f"samples lack {missing} (a `run_nuts` posterior's samples)")
    for name, value in (("current_cycle", current_cycle), ("dsigma", dsigma)):
        check_finite(name, value)
    check_nonnegative("current_cycle", current_cycle)
    check_positive("threshold", threshold)
    check_positive("dsigma", dsigma)
    check_positive("step", step)
    if isinstance(max_grid, bool) or not isinstance(max_grid, int) or max_grid < 2:
        raise ValueError(f"max_grid must be an integer >= 2, got {max_grid!r}")
    if horizon is not None:
        check_positive("horizon", horizon)
        if horizon / step > max_grid:
            raise ValueError(f"horizon / step = {horizon / step:.3g} grid points exceeds "
                             f"max_grid = {max_grid}: use a coarser step")
    m, log_c, s, a0 = (jnp.asarray(samples[k]) for k in ("m", "log_c", "s", "a0"))
    shapes = {k: np.shape(samples[k]) for k in ("m", "log_c", "s", "a0")}
    if len(set(shapes.values())) != 1:
        raise ValueError(f"samples must all have one shape, got {shapes}")
    if m.ndim != 1 or m.size == 0:
        raise ValueError(f"samples must be 1-D and non-empty, got shape {m.shape}")
    c = jnp.exp(log_c)
    eol = paris_cycles_to(threshold, m, c, dsigma, a0)
    # A sample whose path passed the threshold before now has failed: RUL 0.
    exact = np.maximum(np.asarray(eol - current_cycle), 0.0)
    if not noise:
        return exact
    if key is None:
        raise ValueError("noise=True needs a PRNG key")
    check_key("key", key)
    finite = exact[np.isfinite(exact) & (exact > 0)]
    if horizon is not None:
        span = horizon
    else:
        span = 3.0 * float(np.percentile(finite, 99)) if finite.size else 1e4
        span = min(span, (max_grid - 1) * step)
    grid = current_cycle + jnp.arange(0.0, span + step, step)

    background = samples.get("background")
    if background is not None and observe is None:
        raise ValueError("samples carry a background but no observe map was given")
    bg = jnp.ones_like(m) if background is None else jnp.asarray(background)

    def one(mi, ci, si, ai, bi, k):
        a = paris_crack(grid, mi, ci, dsigma, ai)
        a = jnp.where(jnp.isfinite(a), a, 1e3)
        if observe is None:
            h, level = a, threshold
        else:  # a background inferred per sample (`ParisPriors.background`) applies here
            g = observe if background is None else observe.with_background(bi)
            h, level = jnp.maximum(g(a), 1e-300), g(jnp.asarray(threshold))
        eta, zeta = lognormal_params(h, si)
        noisy = jnp.exp(eta + zeta * jax.random.normal(k, h.shape))
        above = noisy >= level
        i = jnp.argmax(above)
        prev = jnp.maximum(i - 1, 0)
        frac = jnp.clip((level - noisy[prev]) / (noisy[i] - noisy[prev] + 1e-300), 0, 1)
        crossing = jnp.where(i == 0, grid[0], grid[prev] + frac * step)
        return jnp.where(jnp.any(above), crossing - current_cycle, jnp.inf)

    keys = jax.random.split(key, m.shape[0])
    chunk = max(1, min(m.shape[0], CHUNK_POINTS // grid.shape[0]))
    run = jax.jit(lambda *xs: jax.lax.map(lambda x: one(*x), xs, batch_size=chunk))
    return np.asarray(run(m, c, s, a0, bg, keys))


def percentiles(values, qs=(5, 50, 95)) -> dict[str, float]:
    """Percentiles keyed by their number as a string (`"5"`, `"50"`, `"95"`). `inf` (a
    path that never fails within the horizon) counts as the largest value; NaN or no
    values at all are a `ValueError`."""
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0:
        raise ValueError("no values to take percentiles of (empty)")
    if np.any(np.isnan(values)):
        raise ValueError(f"{int(np.sum(np.isnan(values)))} of {values.size} values are NaN")
    if np.any(values == -np.inf):
        raise ValueError("values contain -inf")
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 0.0
    # np.percentile interpolates inf - inf into NaN: stand inf in by a huge finite value,
    # then any percentile above the largest finite value lies (partly) in the inf tail.
    stand_in = np.where(np.isinf(values), 1e300, values)
    out = {}
    for q in qs:
        v = float(np.percentile(stand_in, q))
        out[str(q)] = np.inf if v > top else v
    return out


def relative_accuracy(true_rul: float, predicted_rul: float) -> float:
    """RA $= 1 - |r^* - \\hat r| / r^*$."""
    check_positive("true_rul", true_rul)
    check_finite("predicted_rul", predicted_rul)
    return 1.0 - abs(true_rul - predicted_rul) / true_rul


def alpha_lambda(true_rul: float, rul_distribution, alpha: float = 0.2,
                 beta: float = 0.5) -> dict:
    """alpha-lambda accuracy: the share of the RUL distribution within
    $[(1-\\alpha) r^*, (1+\\alpha) r^*]$, and whether it reaches `beta`."""
    check_positive("true_rul", true_rul)
    r = np.asarray(rul_distribution, dtype=float).ravel()
    if r.size == 0 or not np.all(np.isfinite(r)):
        raise ValueError("the RUL distribution must be non-empty and finite (cap "
                         "never-failing samples at a horizon first)")
    mass = float(np.mean((r >= (1 - alpha) * true_rul) & (r <= (1 + alpha) * true_rul)))
    return {"alpha": alpha, "beta": beta, "probability_mass": mass, "passed": mass >= beta}


def _phm_accuracy(er):
    r"""$A(E_r)$: $\exp(-\ln 2\,|E_r|/5)$ when late ($E_r \le 0$), else
    $\exp(-\ln 2\,E_r/20)$ (written with $|E_r|$ so that neither branch overflows)."""
    return np.exp(-np.log(2.0) * np.abs(er) / np.where(er <= 0, 5.0, 20.0))


def phm2012_score(actual_rul, predicted_rul) -> dict:
    """The IEEE PHM 2012 challenge score (`method.md` section 7; higher is better, 1 is
    perfect). Per unit, $E_r = 100 (r^* - \\hat r) / r^*$ and
    $A = \\exp(-\\ln(0.5) E_r / 5)$ when $E_r \\le 0$ (late: predicted life too long,
    punished harder), $A = \\exp(\\ln(0.5) E_r / 20)$ when $E_r > 0$; the score is the mean
    of $A$. Arrays, or dicts keyed by unit name (the same keys)."""
    if isinstance(actual_rul, dict):
        if not isinstance(predicted_rul, dict) or set(actual_rul) != set(predicted_rul):
            raise ValueError("actual and predicted RUL must have the same unit names")
        names = sorted(actual_rul)
        actual = np.array([actual_rul[n] for n in names], dtype=float)
        predicted = np.array([predicted_rul[n] for n in names], dtype=float)
    else:
        names = None
        actual = np.asarray(actual_rul, dtype=float)
        predicted = np.asarray(predicted_rul, dtype=float)
        if actual.shape != predicted.shape or actual.ndim != 1:
            raise ValueError(f"actual and predicted RUL must be 1-D of one length, got "
                             f"{actual.shape} and {predicted.shape}")
    if actual.size == 0:
        raise ValueError("no units to score (empty RUL)")
    if not (np.all(np.isfinite(actual)) and np.all(np.isfinite(predicted))):
        raise ValueError("RUL values contain NaN or inf")
    if np.any(actual <= 0):
        raise ValueError("actual RUL must be > 0 (the percent error divides by it)")
    er = 100.0 * (actual - predicted) / actual
    a = _phm_accuracy(er)
    out = {"percent_error": er, "accuracy": a, "score": float(np.mean(a))}
    if names is not None:
        out["percent_error"] = dict(zip(names, er.tolist()))
        out["accuracy"] = dict(zip(names, a.tolist()))
    return out


def phm2012_point_estimate(rul_distribution, *, horizon: float | None = None,
                           n_candidates: int = 199) -> float:
    """The point RUL that maximises the expected PHM 2012 accuracy $A$ under a predictive
    RUL distribution (samples): the Bayes action for the challenge's asymmetric score.
    Late predictions cost more than early ones, so it sits below the median when the
    distribution is wide. Candidates are the distribution's quantiles 0.5 ... 99.5 %.

    `horizon`: samples capped there mean "at least this long": they count in the
    expectation as the horizon, and the horizon itself is a candidate (it is the Bayes
    action when enough mass lies there), but their quantiles are not."""
    r = np.asarray(rul_distribution, dtype=float).ravel()
    if r.size == 0 or not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ValueError("the RUL distribution must be non-empty, finite and >= 0 "
                         "(cap never-failing samples at a horizon first)")
    if horizon is not None:
        check_positive("horizon", horizon)
    pool = r if horizon is None else r[r < horizon]
    if pool.size == 0:
        return float(horizon)
    candidates = np.quantile(pool, np.linspace(0.005, 0.995, n_candidates))
    if horizon is not None:
        candidates = np.append(candidates, float(horizon))
    actual = np.maximum(r, 1e-12)[:, None]
    er = 100.0 * (actual - candidates[None, :]) / actual
    return float(candidates[np.argmax(_phm_accuracy(er).mean(axis=0))])
