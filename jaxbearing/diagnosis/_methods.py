"""The methods beside the kurtogram's band that see a spectrum of their own: the band
search (each family in every band of the kurtogram's tree, Bonferroni over the bands)
and the squared improved envelope spectrum ("ies": the cyclic coherence of independent
carriers, each over its own floor, averaged)."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from ..signal._cyclic import default_window, spectral_coherence
from ..signal._kurtogram import kurtogram_layout
from ._comb import LN2, null_windows_mean
from ._families import FAMILIES, _comb_layout, _scales, _ses_power, _test_families


IES_STRIDE = 3  # the "ies" method's carriers: every third (see `ies_layout`)


def ies_layout(fs, n, fr_max, geometry, settings):
    """`(alpha_max, nw, carriers, hw, n_lines)` of the "ies" method (the last two: the
    combs' window half-width and most lines, for the null): the cyclic frequencies its combs
    and their floor windows reach (rounded up to 50 Hz, so that nearby speeds share one
    compilation), the window, and the carriers averaged: every `IES_STRIDE`-th (carriers 3
    apart of a periodic Hann window are uncorrelated on white noise; 1 and 2 apart their
    values correlate by 2/3 and 1/6, and the null, which averages independent spectra,
    would be too narrow), whose partner `p` carriers up stays below `fmax_fraction` fs at
    every shift."""
    orders, top, hw, _, _ = _comb_layout(fs, n, fr_max, geometry, settings)
    alpha_max = 50.0 * math.ceil((top * fr_max * (1 + settings.speed_search)
                                  + (hw + 4) * fs / n) / 50.0)
    nw = settings.ies_window or default_window(fs)
    dfc = fs / nw
    k = np.arange(nw // 2 + 1)
    ok = ((k * dfc >= settings.fmin_hz - 1e-9)
          & ((k + round(alpha_max / dfc)) * dfc <= settings.fmax_fraction * fs + 1e-9))
    carriers = k[ok][::IES_STRIDE]
    if carriers.size < 2:
        raise ValueError(f"the ies method needs carriers {dfc:g} Hz apart from "
                         f"{settings.fmin_hz:g} Hz whose partner {alpha_max:g} Hz up stays "
                         f"below {settings.fmax_fraction * fs:g} Hz: lower ies_window or "
                         "use another method")
    n_lines = max(int(o.shape[0]) for o in orders.values())
    return alpha_max, nw, tuple(int(c) for c in carriers), hw, n_lines


def _ies_power(x, fs, alpha_max, nw, carriers):
    """The squared coherence of each of `carriers` over its own median (over the cyclic
    frequencies: a carrier that holds aperiodic impacts has a higher floor, and unequal
    floors would leave the mean fewer degrees of freedom than its null), averaged; its
    bin spacing; the band the carrier pairs span (Hz)."""
    coh = spectral_coherence(x, fs, alpha_max, nw)
    power = jnp.abs(coh.coherence[jnp.asarray(carriers)]) ** 2  # (K, A)
    power = power / jnp.median(power[:, 1:], axis=-1, keepdims=True)
    top = carriers[-1] + round(alpha_max * nw / fs)  # the largest shift
    return jnp.mean(power, axis=0), coh.alpha_step_hz, jnp.asarray(
        [carriers[0] * fs / nw, top * fs / nw])


def _ies_dof_index(power, counts):
    """Which of the nulls (means of `counts` independent spectra, increasing) the record's
    own spread allows: the largest count whose Gamma(count) quantile ratio q90/q50 is at
    least the record's. Carriers are independent on Gaussian noise, but aperiodic impacts
    that ring in several carriers give them one and the same cyclic spectrum: the mean
    then has fewer degrees of freedom than carriers, its spread is wider, and the null of
    a smaller count holds (the lines are too few bins to move the quantiles)."""
    import scipy.stats

    ratio = jnp.quantile(power[1:], 0.9) / jnp.quantile(power[1:], 0.5)
    table = jnp.asarray([scipy.stats.gamma.ppf(0.9, c) / scipy.stats.gamma.ppf(0.5, c)
                         for c in counts])  # decreasing in the count
    return jnp.maximum(jnp.sum(table >= ratio) - 1, 0)


def shaft_present_above(count: int) -> float:
    """The threshold on `u` above which a shaft harmonic counts as present, for a
    spectrum averaged over `count` independent ones (`u` = ln 2 times the value over its
    local median): the one that a bin without a line exceeds with probability 4.5e-5,
    as `u > 10` for a single exponential spectrum."""
    import scipy.stats

    return float(LN2 * scipy.stats.gamma.isf(math.exp(-10.0), count)
                 / scipy.stats.gamma.median(count))


def ies_inputs(fs, n, speeds, geometry, settings):
    """What `_diagnose_core` needs for the "ies" method, or None when it is not used."""
    if "ies" not in settings.methods:
        return None
    alpha_max, nw, carriers, hw, n_lines = ies_layout(fs, n, float(np.max(speeds)), geometry,
                                                      settings)
    k = len(carriers)
    counts = tuple(sorted({max(1, round(k ** (j / 7))) for j in range(8)}))  # 1 ... k
    windows = jnp.stack([jnp.asarray(null_windows_mean(settings.null_draws, n_lines, hw,
                                                       settings.null_seed, c))
                         for c in counts])
    return alpha_max, nw, carriers, windows, counts


def fitting_bands(fs, level, min_band, fmin, fmax) -> list:
    """`[(lo, hi), ...]` Hz: the bands of the kurtogram's tree down to `level` that are
    at least `min_band` wide and lie inside [`fmin`, `fmax`]."""
    return [(a, a + w) for _, w, starts in kurtogram_layout(fs, level) for a in starts
            if w >= min_band - 1e-9 and a >= fmin - 1e-9 and a + w <= fmax + 1e-9]


def search_bands(fs, min_band, settings) -> np.ndarray:
    """`(B, 2)` Hz: the bands of the kurtogram's tree down to `settings.band_search_level`
    that are at least `min_band` wide and lie inside [`fmin_hz`, `fmax_fraction` fs]."""
    fmax = settings.fmax_fraction * fs
    rows = fitting_bands(fs, settings.band_search_level, min_band, settings.fmin_hz, fmax)
    if not rows:
        raise ValueError(f"no band of the tree to level {settings.band_search_level} is "
                         f"{min_band:.4g} Hz wide inside [{settings.fmin_hz:g}, {fmax:.4g}] Hz")
    return np.asarray(rows, dtype=float)


def band_search_all(x, fs, df, shaft_hz, orders, windows, settings, min_band, n_shaft):
    """Every family tested in every band of `search_bands` (`_test_families` per band,
    stacked on a leading axis), and the bands."""
    bands = jnp.asarray(search_bands(fs, min_band, settings))
    scales = _scales(settings)

    def one(band):
        power = _ses_power(x, fs, band[0], band[1], settings.edge_fraction)
        return _test_families(power, df, shaft_hz, orders, windows, scales, n_shaft)

    return jax.lax.map(one, bands), bands


def band_search(x, fs, df, shaft_hz, orders, windows, settings, min_band, n_shaft):
    """Per family, the band where its p-value is smallest, that p-value times the number
    of bands (Bonferroni), and the bands chosen (one per family)."""
    res, bands = band_search_all(x, fs, df, shaft_hz, orders, windows, settings, min_band,
                                 n_shaft)
    out, chosen = {"shaft_scale": res["shaft_scale"][0]}, {}
    for fam in FAMILIES:
        i = jnp.argmin(res[fam]["log_p"])
        out[fam] = jax.tree.map(lambda v: v[i], res[fam])
        for k in ("log_p", "log_p_comb", "log_p_without_largest", "log_p_first"):
            out[fam][k] = jnp.minimum(out[fam][k] + math.log(bands.shape[0]), 0.0)
        chosen[fam] = bands[i]
    return out, chosen


def ies_test(x, fs, shaft_hz, orders, settings, n_shaft, ies):
    """The families' tests on the record's squared IES (`ies`: `ies_inputs`), and the band
    its carrier pairs span."""
    power, step, band = _ies_power(x, fs, *ies[:3])
    i = _ies_dof_index(power, ies[4])
    present = jnp.asarray([shaft_present_above(c) for c in ies[4]])[i]
    return _test_families(power, step, shaft_hz, orders, ies[3][i], _scales(settings),
                          n_shaft, present), band
