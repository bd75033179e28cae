r"""A test of a family of fault lines against the noise floor of a squared envelope
spectrum, with the shaft speed refined inside it, and its null distribution.

**The normalised spectrum.** Let $P_k = |S_k|^2$ be the power of the squared envelope
spectrum (SES) at bin $k$. Where the SES holds no line, $S_k$ is close to a circular
complex Gaussian (the squared envelope of Gaussian noise, Hann-windowed), so $P_k$ is
exponential. Divided by its local median and multiplied by $\ln 2$, it is Exp(1):

$$u_k = \ln 2 \; P_k / \operatorname{median}_{|j - c| \le h,\ j - c \text{ even}} P_j$$

(every second bin: neighbouring bins of a Hann-windowed spectrum are correlated).

**The comb statistic.** A family (say BPFO) predicts lines at orders $o_1, \dots, o_L$ of
the shaft speed $f_r$ (harmonics, sidebands). The speed the file states is uncertain
(CWRU's rpm is written by hand; races slip), so the comb is stretched by one factor $s$
within $\pm\delta$ and the best fit is kept:

$$T = \max_{|s - 1| \le \delta} \sum_{l=1}^{L} \max_{|k - o_l f_r s/\Delta f| \le 1} u_k,
\qquad \hat s = \arg\max .$$

$\hat s$ is the speed refinement: the shaft speed the lines say, as a factor of the one
given.

**Its null distribution.** Under "no line", $T$ depends only on the geometry (the orders,
$f_r/\Delta f$, $\delta$): it is drawn by Monte Carlo from Hann-correlated complex Gaussian
spectra ($S_k = z_k/2 - (z_{k-1} + z_{k+1})/4$, exactly what a Hann window does to white
spectral values), through the same median normalisation and the same search. The p-value
is the empirical tail, and beyond the 90 % quantile of the draws a peaks-over-threshold
exponential tail fitted to them, so that p-values far below `1 / draws` still rank.
Nothing here is fitted to bearing data.
"""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np


LN2 = math.log(2.0)


def comb_window_bins(df: float, fr_max: float, orders_max: float, search: float,
                     floor_halfwidth_hz: float) -> int:
    """Half-width, in bins, of the window around each line: the floor's half-width, and at
    least the search span of the highest line plus 2 bins. Rounded up to a multiple of 16
    so that nearby speeds share one compiled program."""
    need = max(floor_halfwidth_hz / df, search * orders_max * fr_max / df + 2)
    return int(16 * math.ceil(need / 16))


def _line_windows(power, centres, hw):
    """Windows of `2 hw + 1` bins centred on the nearest bins of `centres` (in bins)."""
    size = 2 * hw + 1
    c = jnp.round(centres).astype(int)
    start = jnp.clip(c - hw, 0, power.shape[-1] - size)
    win = jax.vmap(lambda s: jax.lax.dynamic_slice_in_dim(power, s, size))(start)
    return win, c - start  # (L, size), index of the centre bin in each window


def _comb_from_windows(win, centre_idx, centres, scales, keep=None):
    """The comb statistic on line windows `(..., L, size)` of SES power: per scale the sum
    over lines of the normalised power (max over the nearest 3 bins) at `centres * scale`.
    The floor is the median of every second bin of the window (neighbouring bins of a
    Hann-windowed spectrum are correlated). `keep` `(S, L)`, 1 or 0: positions to count
    (0 where a line would sit on a shaft harmonic, a nuisance). Returns
    `(T, s_hat, u at s_hat, T without its largest line, the first line alone)` (the last
    two searched over the scales on their own: the comb's evidence once its strongest
    line is set aside, and its fundamental's)."""
    floor = jnp.median(win[..., ::2], axis=-1, keepdims=True)
    u = LN2 * win / floor
    u3 = jnp.maximum(jnp.maximum(u[..., 1:-1], u[..., :-2]), u[..., 2:])  # bins 1..size-2
    size = win.shape[-1]
    offset = jnp.round(centres[None, :] * scales[:, None]).astype(int) - jnp.round(
        centres).astype(int)[None, :]  # (S, L) bins from each window's centre
    nearest = jnp.clip(centre_idx[None, :] + offset, 1, size - 2)  # into u
    lines = jnp.arange(centres.shape[0])[None, :]
    vals = u3[..., lines, nearest - 1]  # (..., S, L); u3[i] is centred on u[i + 1]
    if keep is not None:
        vals = vals * keep
    total = jnp.sum(vals, axis=-1)
    t_drop = jnp.max(total - jnp.max(vals, axis=-1), axis=-1)
    t_first = jnp.max(vals[..., 0], axis=-1)
    k = jnp.argmax(total, axis=-1)
    t = jnp.max(total, axis=-1)
    at = jnp.take_along_axis(vals, k[..., None, None], axis=-2)[..., 0, :]
    # The speed factor: where the max over 3 bins is flat (every line's window holds its
    # peak), argmax would return the plateau's low end. Among the scales of largest
    # total, keep those whose nearest bins are largest too, and take their centre.
    centre = u[..., lines, nearest]
    if keep is not None:
        centre = centre * keep
    centre = jnp.sum(centre, axis=-1)
    best = total >= t[..., None] * (1 - 1e-12)
    centre = jnp.where(best, centre, -jnp.inf)
    top = centre >= jnp.max(centre, axis=-1, keepdims=True) * (1 - 1e-12)
    s_hat = jnp.sum(jnp.where(top, scales, 0.0), axis=-1) / jnp.sum(top, axis=-1)
    return t, s_hat, at, t_drop, t_first


def shaft_nuisance_mask(df, shaft_hz, orders, scales, shaft_scale, present,
                        guard_bins: float = 2.0):
    """`(S, L)`: 0 where line `l` of the comb at scale `s` falls within `guard_bins` bins
    of a shaft harmonic `h shaft_hz shaft_scale` that is `present` (a boolean per
    harmonic h = 1, 2, ...), else 1. Shaft harmonics are discrete lines of the machine,
    not of the bearing: a comb stretched within +-3 % could land one of its lines on one
    (2 BPFO x 0.976 = 7 fr) and be called significant on the strength of that line
    alone."""
    pos = orders[None, :] * scales[:, None] * shaft_hz  # (S, L) Hz
    order = jnp.arange(1, present.shape[0] + 1)
    h = order * shaft_hz * shaft_scale
    # The factor comes from the first 3 harmonics, to a bin at the third: harmonic h is
    # placed to h/3 bins.
    guard = (guard_bins + order / 3.0) * df
    dist = jnp.where(present, jnp.abs(pos[..., None] - h) - guard, jnp.inf)
    near = jnp.min(dist, axis=-1) <= 0.0
    return jnp.where(near, 0.0, 1.0)


def shaft_scale_estimate(power, df, shaft_hz, scales, harmonics: int, hw: int,
                         present_above: float = 10.0):
    """The shaft's own speed factor, and which of its first `harmonics` harmonics are
    present in the SES. The factor is fitted to harmonics 1-3 only (the sum of
    log(1 + u) at their nearest bins, so that no single line decides): no fault line lies
    within 3 % of 1, 2 or 3 times the shaft speed, so they cannot pull it, whereas a
    comb of many harmonics would align some with fault lines. A harmonic is present where
    its normalised power (max over its guard of `h/3 + 1` bins) exceeds `present_above`
    (Exp(1) under the null: 4.5e-5 per bin)."""
    orders = jnp.arange(1, harmonics + 1, dtype=float)
    centres = orders * shaft_hz / df
    win, cidx = _line_windows(power, centres, hw)
    floor = jnp.median(win[..., ::2], axis=-1, keepdims=True)
    u = LN2 * win / floor
    size = win.shape[-1]
    offset = jnp.round(centres[None, :3] * scales[:, None]).astype(int) - jnp.round(
        centres[:3]).astype(int)[None, :]
    nearest = jnp.clip(cidx[None, :3] + offset, 0, size - 1)
    vals = jnp.log1p(u[jnp.arange(3)[None, :], nearest])  # (S, 3)
    scale = scales[jnp.argmax(jnp.sum(vals, axis=-1))]
    at = jnp.round(centres * scale).astype(int) - jnp.round(centres).astype(int) + cidx
    reach = jnp.ceil(orders / 3.0 + 1.0).astype(int)
    j = jnp.arange(size)[None, :]
    local = jnp.where(jnp.abs(j - at[:, None]) <= reach[:, None], u, 0.0)
    return scale, jnp.max(local, axis=-1) > present_above


def comb_statistic(power, df, shaft_hz, orders, scales, hw, keep=None):
    """`(T, s_hat, u_lines, T_drop, T_first)`: the comb statistic of the lines at `orders`
    of `shaft_hz` in the SES power `power` (bins `df` Hz apart), searched over `scales`,
    with the normalised power of each line at the best scale, the statistic without its
    largest line and that of its first line alone (`keep`: see `_comb_from_windows`)."""
    centres = orders * shaft_hz / df
    win, cidx = _line_windows(power, centres, hw)
    return _comb_from_windows(win, cidx, centres, scales, keep)


@functools.lru_cache(maxsize=8)
def null_windows(draws: int, n_lines: int, hw: int, seed: int) -> np.ndarray:
    """`draws` sets of `n_lines` windows of `2 hw + 1` bins of SES power without lines:
    Hann-correlated circular complex Gaussian values, `|z_k / 2 - (z_{k-1} + z_{k+1}) / 4|^2`.
    Drawn once per shape (NumPy, seeded) and reused: they do not depend on the record."""
    return _hann_power(np.random.default_rng(seed), (draws, n_lines, 2 * hw + 3))


def _hann_power(rng, shape):
    """`|z_k / 2 - (z_{k-1} + z_{k+1}) / 4|^2` of circular complex Gaussian `z` of `shape`
    (the last axis loses its two ends)."""
    z = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    return np.abs(0.5 * z[..., 1:-1] - 0.25 * (z[..., :-2] + z[..., 2:])) ** 2


@functools.lru_cache(maxsize=16)
def null_windows_mean(draws: int, n_lines: int, hw: int, seed: int, count: int) -> np.ndarray:
    """Like `null_windows`, each value the mean of `count` independent ones: the null of
    a spectrum averaged over `count` independent carriers (the squared coherence of
    `diagnose`'s `"ies"` method, Gamma(count)-distributed in each bin)."""
    rng = np.random.default_rng(seed)
    total = np.zeros((draws, n_lines, 2 * hw + 1))
    for _ in range(count):
        total += _hann_power(rng, (draws, n_lines, 2 * hw + 3))
    return total / count


def null_comb_statistics(windows, df, shaft_hz, orders, scales, keep=None):
    """`comb_statistic` on each set of line-free `windows` (`null_windows`): draws of the
    statistic under the null, for the lines at `orders` of `shaft_hz`, with the same
    positions left out (`keep`) as in the record: `(T, T_drop, T_first)`, each
    `(draws,)`."""
    centres = orders * shaft_hz / df
    n_lines, size = orders.shape[0], windows.shape[-1]
    cidx = jnp.full((n_lines,), (size - 1) // 2)  # the real lines' offsets, own windows
    # In batches of 100 draws: all at once, a 60 s record's windows (2401 bins) and their
    # sorted copies for the median held 2.4 GB.

    def parts(w):
        t, _, _, t_drop, t_first = _comb_from_windows(w, cidx, centres, scales, keep)
        return t, t_drop, t_first

    return jax.lax.map(parts, windows[:, :n_lines], batch_size=100)


def tail_log_p(t, null):
    """log p-value of `t` under the null draws `null`: the empirical tail
    `(1 + #{null >= t}) / (draws + 1)` up to the draws' 90 % quantile, and beyond it the
    exponential tail `0.1 exp(-(t - q90) / beta)`, `beta` the draws' mean excess over q90
    (peaks over threshold with shape 0, the tail of sums of exponentials)."""
    null = jnp.sort(null)
    draws = null.shape[-1]
    q90 = null[int(0.9 * draws)]
    excess = jnp.where(null > q90, null - q90, 0.0)
    beta = jnp.sum(excess) / jnp.maximum(jnp.sum(null > q90), 1)
    empirical = jnp.log((1.0 + jnp.sum(null >= t)) / (draws + 1.0))
    tail = jnp.log(0.1) - (t - q90) / beta
    return jnp.where(t <= q90, empirical, jnp.minimum(tail, jnp.log(0.1)))
