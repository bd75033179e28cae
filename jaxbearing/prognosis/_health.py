r"""Health-indicator (HI) quality criteria and their ranking (`method.md` section 5).

For one HI sequence $x_1..x_K$ at times $t_1..t_K$:

- monotonicity $\mathrm{Mon} = |\#(\Delta x > 0) - \#(\Delta x < 0)| / (K - 1)$;
- robustness $\mathrm{Rob} = \frac1K \sum_k \exp(-|(x_k - x_k^T)/x_k|)$, where the trend
  $x^T$ is a centred moving average of `window` points whose window shrinks
  symmetrically at the ends (so a straight line is its own trend);
- trendability: the Pearson correlation of $x$ with $t$, with the factors $K$ in the
  denominator that the thesis drops (erratum 4);
- prognosability (Coble & Hines 2009), over several run-to-failure units $u$:
  $\exp(-\mathrm{std}_u(x^f) / \mathrm{mean}_u|x^f - x^s|)$, with the start and
  failure values $x^s, x^f$ the trend's first and last points.

The criteria are statistics of concrete, validated sequences and return NumPy values;
`moving_average` is JAX (vmappable) since it also smooths indicators inside models.

??? cite "Reference"
    J. Coble, J. W. Hines, "Identifying optimal prognostic parameters from data: a genetic
    algorithms approach", Annual Conference of the PHM Society (2009).
"""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float


def _check_sequence(x, name="health indicator") -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim < 1 or x.shape[-1] < 3:
        raise ValueError(f"{name} needs at least 3 values along its last axis, got "
                         f"shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return x


def moving_average(x: Float[ArrayLike, "... K"], window: int = 5) -> Float[Array, "... K"]:
    """Centred moving average of `window` (odd) points along the last axis; near the ends
    the window shrinks symmetrically (1 point at the ends, 3 next to them, ...)."""
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd number >= 1, got {window}")
    x = jnp.asarray(x)
    k = x.shape[-1]
    i = np.arange(k)
    half = np.minimum(np.minimum(window // 2, i), k - 1 - i)
    c = jnp.concatenate([jnp.zeros(x.shape[:-1] + (1,)), jnp.cumsum(x, axis=-1)], axis=-1)
    lo, hi = i - half, i + half + 1
    return (c[..., hi] - c[..., lo]) / (hi - lo)


def monotonicity(x) -> np.ndarray:
    """$|\\#(\\Delta x > 0) - \\#(\\Delta x < 0)| / (K - 1)$ in [0, 1]."""
    x = _check_sequence(x)
    d = np.diff(x, axis=-1)
    return np.abs(np.sum(d > 0, axis=-1) - np.sum(d < 0, axis=-1)) / (x.shape[-1] - 1)


def robustness(x, window: int = 5) -> np.ndarray:
    """$\\frac1K\\sum_k \\exp(-|(x_k - x^T_k) / x_k|)$ in (0, 1], trend by
    `moving_average(x, window)`. Needs $x_k \\neq 0$."""
    x = _check_sequence(x)
    if np.any(x == 0):
        raise ValueError("robustness divides by the indicator: it must not be 0")
    # The trend in NumPy float64: `moving_average` is JAX and, without x64, its float32
    # running sum loses digits over long sequences (10 % off robustness at 1e5 points).
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd number >= 1, got {window}")
    k = x.shape[-1]
    i = np.arange(k)
    half = np.minimum(np.minimum(window // 2, i), k - 1 - i)
    c = np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.cumsum(x, axis=-1)], axis=-1)
    trend = (c[..., i + half + 1] - c[..., i - half]) / (2 * half + 1)
    return np.mean(np.exp(-np.abs((x - trend) / x)), axis=-1)


def trendability(x, t) -> np.ndarray:
    """Pearson correlation of `x` with the time `t` (signed, in [-1, 1])."""
    x = _check_sequence(x)
    t = _check_sequence(t, "time")
    t = np.broadcast_to(t, x.shape)
    k = x.shape[-1]
    num = k * np.sum(x * t, -1) - np.sum(x, -1) * np.sum(t, -1)
    den = np.sqrt((k * np.sum(x**2, -1) - np.sum(x, -1) ** 2)
                  * (k * np.sum(t**2, -1) - np.sum(t, -1) ** 2))
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


def prognosability(units, window: int = 5) -> float:
    """Coble & Hines's prognosability over run-to-failure `units` (a list of 1-D
    sequences, possibly of different lengths), from their trends' start and end values."""
    if len(units) < 2:
        raise ValueError(f"prognosability needs at least 2 units, got {len(units)}")
    ends, spans = [], []
    for u in units:
        trend = np.asarray(moving_average(_check_sequence(u), window))
        ends.append(trend[-1])
        spans.append(abs(trend[-1] - trend[0]))
    span = np.mean(spans)
    if span == 0:
        return 0.0
    return float(np.exp(-np.std(ends) / span))


def rank_indicators(indicators: dict, t=None, *, window: int = 5) -> list[dict]:
    """Score and rank health indicators.

    `indicators`: name -> one sequence `(K,)`, or a list of sequences (one per
    run-to-failure unit, lengths may differ). `t`: the times (same layout; default the
    index). Monotonicity, robustness and |trendability| are averaged over units;
    prognosability needs two units or more. The `score` is the mean of the available
    criteria; rows come best first.
    """
    rows = []
    for name, seqs in indicators.items():
        units = [seqs] if np.ndim(seqs[0]) == 0 else list(seqs)
        if t is None:
            times = [np.arange(len(u), dtype=float) for u in units]
        else:
            times = [t] if np.ndim(t[0]) == 0 else list(t)
            if len(times) == 1 and len(units) > 1:
                times = times * len(units)
            if len(times) != len(units) or any(len(a) != len(b)
                                                for a, b in zip(times, units)):
                raise ValueError(f"times and indicator {name!r} differ in layout")
        mon = float(np.mean([monotonicity(u) for u in units]))
        rob = float(np.mean([robustness(u, window) for u in units]))
        tre = [float(trendability(u, tt)) for u, tt in zip(units, times)]
        row = {"indicator": name, "monotonicity": mon, "robustness": rob,
               "trendability": float(np.mean(tre)),
               "abs_trendability": float(np.mean(np.abs(tre)))}
        crit = [mon, rob, row["abs_trendability"]]
        if len(units) > 1:
            row["prognosability"] = prognosability(units, window)
            crit.append(row["prognosability"])
        row["score"] = float(np.mean(crit))
        rows.append(row)
    return sorted(rows, key=lambda r: -r["score"])


def block_average(x, t, size: int, *, align: str = "start"):
    """Means of consecutive blocks of `size` samples of `x`, stamped with the time of each
    block's last sample. Returns `(times, means)`: times first, as `run_two_stage` and
    `fit_population` take them (the reverse of the arguments' order). `align="start"`:
    blocks from the first sample, an incomplete final block dropped; `align="end"`: blocks
    end at the last sample, an incomplete first block dropped (a prognosis then counts
    from the last sample, not the last complete block)."""
    x = _check_sequence(x)
    t = np.asarray(t, dtype=float)
    if t.shape != x.shape or x.ndim != 1:
        raise ValueError(f"x and t must be 1-D of one length, got {x.shape}, {t.shape}")
    if size < 1 or x.size // size < 3:
        raise ValueError(f"block size {size} leaves fewer than 3 blocks of {x.size} samples")
    if align not in ("start", "end"):
        raise ValueError(f"align must be 'start' or 'end', got {align!r}")
    k = x.size // size
    first = 0 if align == "start" else x.size - k * size
    t, x = t[first: first + k * size], x[first: first + k * size]
    return t.reshape(k, size)[:, -1], x.reshape(k, size).mean(axis=1)


def normalise_to_healthy(x, healthy_fraction: float = 0.5):
    """`x` over its healthy level: the median of the first `healthy_fraction` of the
    sequence. Returns `(normalised, level)`."""
    x = _check_sequence(x)
    if not 0 < healthy_fraction <= 1:
        raise ValueError(f"healthy_fraction must lie in (0, 1], got {healthy_fraction}")
    level = float(np.median(x[: max(int(x.size * healthy_fraction), 1)]))
    if level <= 0:
        raise ValueError("the healthy level is <= 0: cannot normalise by it")
    return x / level, level


def baseline_distance(spectra, healthy_fraction: float = 0.5) -> np.ndarray:
    r"""Distance of each snapshot's spectrum from the unit's own healthy baseline.

    `spectra` `(K, B)`: positive band values of `K` snapshots in time order, energies
    or RMS (the distance of energies is twice that of their RMS: say which). The
    baseline is the per-band median of the first `healthy_fraction` of the snapshots,
    $b_j$; the distance of snapshot $k$ is the RMS log ratio
    $d_k = \sqrt{\frac1B \sum_j (\ln x_{kj} - \ln b_j)^2}$: $|\ln r|$ for a spectrum $r$
    times the baseline in every band, and near the bands' scatter while healthy. A fault
    that raises a few bands moves it before it moves the overall RMS, where the broad
    bands dominate. Returns `(K,)`."""
    x = np.asarray(spectra, dtype=float)
    if x.ndim != 2 or x.shape[0] < 3 or x.shape[1] < 1:
        raise ValueError(f"spectra must be (snapshots >= 3, bands >= 1), got shape "
                         f"{x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("spectra contain NaN or inf")
    if not np.all(x > 0):
        raise ValueError("spectra must be > 0 (band energies): their log is compared")
    if not 0 < healthy_fraction <= 1:
        raise ValueError(f"healthy_fraction must lie in (0, 1], got {healthy_fraction}")
    log = np.log(x)
    base = np.median(log[: max(int(x.shape[0] * healthy_fraction), 1)], axis=0)
    return np.sqrt(np.mean((log - base) ** 2, axis=1))


def shifted_to_one(x) -> np.ndarray:
    """`x - min(x) + 1`: a signed indicator (skewness crosses 0) made positive, as
    robustness divides by the indicator; trendability and monotonicity are unchanged."""
    x = _check_sequence(x)
    return x - x.min() + 1.0


def ranking_table(rows: list[dict]) -> str:
    """The rows of `rank_indicators` as a Markdown table (prognosability when present)."""
    prog = all("prognosability" in r for r in rows)
    head = "| indicator | monotonicity | robustness | trendability |"
    head += " prognosability | score |" if prog else " score |"
    lines = [head, "|---" * (6 if prog else 5) + "|"]
    for r in rows:
        cells = [r["indicator"]] + [f"{r[k]:.3f}" for k in ("monotonicity", "robustness",
                                                             "trendability")]
        if prog:
            cells.append(f"{r['prognosability']:.3f}")
        cells.append(f"{r['score']:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
