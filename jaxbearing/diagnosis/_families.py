"""The fault families and their comb test on one spectrum: each family's lines in orders
of the shaft speed, the squared envelope spectrum of a band, and the test of every
family's comb against that spectrum's noise floor (`_comb.py`), shared by every method
of `diagnose` and by the order domain."""

import math

import jax.numpy as jnp
import numpy as np

from ..dynamics._geometry import BearingGeometry
from ..signal._envelope import envelope_spectrum
from ._comb import (
    LN2,
    comb_statistic,
    comb_window_bins,
    null_comb_statistics,
    shaft_nuisance_mask,
    shaft_scale_estimate,
    tail_log_p,
)


FAMILIES = ("outer_race", "inner_race", "ball")
LABELS = FAMILIES + ("normal",)


def family_orders(geometry: BearingGeometry, harmonics: int = 3) -> dict:
    """The comb of each family, in orders of the shaft speed: `harmonics` harmonics of
    BPFO; of BPFI, then BPFI -+ 1; of 2 BSF, then 2 BSF -+ FTF."""
    h = jnp.arange(1, harmonics + 1, dtype=float)
    bpfo, bpfi = geometry.bpfo_order, geometry.bpfi_order
    bsf2, ftf = 2 * geometry.bsf_order, geometry.cage_order
    return {
        "outer_race": h * bpfo,
        "inner_race": jnp.concatenate([h * bpfi, jnp.stack([bpfi - 1, bpfi + 1])]),
        "ball": jnp.concatenate([h * bsf2, jnp.stack([bsf2 - ftf, bsf2 + ftf])]),
    }


def _ses_power(x, fs, lo, hi, edge_fraction):
    """SES power of `x` in the band [lo, hi] (traced), raised-cosine edges."""
    _, amp = envelope_spectrum(x, fs, (lo, hi), squared=True,
                               edge_hz=edge_fraction * (hi - lo))
    return amp**2


def _test_families(power, df, shaft, orders, windows, scales, n_shaft, present_above=10.0):
    """Per family: the comb statistic of its lines in the SES power `power` (bins `df`
    apart; `shaft` in the same unit, Hz or orders), its log p-value, speed factor and the
    lines' power over the floor in dB. Comb positions on one of the first `n_shaft`
    shaft harmonics that stands out of the floor (at the shaft's own fitted speed factor)
    are left out, in the record and in the null alike.

    The p-value is that of an intersection-union test: the larger of the comb's and of
    a second test's, itself the smaller of the comb's without its largest line and of
    the first line's alone, doubled (Bonferroni). Each part has the test's level, so the
    whole has it. A family is significant only when its lines stand out with any one of
    them set aside, or when its fundamental stands out by itself: one discrete line that
    is not the bearing's (noise bursts at twice the mains frequency put a line at
    480 Hz, on 3 BPFI x 0.986 at 1797 rpm: "inner race", p 1e-17 on the comb alone)
    cannot name a family unless it sits on the family's fundamental, whereas a fault
    whose fundamental dominates its weak harmonics (OR021@3_1's first 5 s: BPFO
    19 dB over the floor, 2 BPFO 9 dB) is still found."""
    hw = _hw(windows)
    shaft_scale, present = shaft_scale_estimate(power, df, shaft, scales, n_shaft, hw,
                                                present_above)
    res = {"shaft_scale": shaft_scale}
    for fam in FAMILIES:
        keep = shaft_nuisance_mask(df, shaft, orders[fam], scales, shaft_scale, present)
        null, null_drop, null_first = null_comb_statistics(windows, df, shaft, orders[fam],
                                                           scales, keep)
        t, s, u, t_drop, t_first = comb_statistic(power, df, shaft, orders[fam], scales,
                                                  hw, keep)
        log_p_comb = tail_log_p(t, null)
        log_p_drop = tail_log_p(t_drop, null_drop)
        log_p_first = tail_log_p(t_first, null_first)
        log_p_second = jnp.minimum(jnp.minimum(log_p_drop, log_p_first) + LN2, 0.0)
        res[fam] = {"log_p": jnp.maximum(log_p_comb, log_p_second), "statistic": t,
                    "scale": s, "log_p_comb": log_p_comb, "log_p_without_largest": log_p_drop,
                    "log_p_first": log_p_first,
                    "lines_db": 10 * jnp.log10(jnp.maximum(u, 1e-300) / LN2)}
    return res


def _hw(windows):
    return (windows.shape[-1] - 1) // 2


def _scales(settings):
    return 1.0 + settings.speed_search * jnp.linspace(-1.0, 1.0, settings.scale_steps)


def _comb_layout(fs, n, fr_max, geometry, settings):
    """`(orders, top_order, hw, min_band, n_shaft)` of the combs at shaft speeds up to
    `fr_max`: the families' orders, the highest, the half-width in bins of each line's
    window (floor window and speed search), and `line_support`'s band and shaft count."""
    orders = family_orders(geometry, settings.harmonics)
    top = max(float(np.max(np.asarray(o))) for o in orders.values())
    hw = comb_window_bins(fs / n, fr_max, top, settings.speed_search,
                          settings.floor_halfwidth_hz)
    return orders, top, hw, *line_support(top, fr_max, settings)


def line_support(top_order, fr_max, settings):
    """`(min_band, n_shaft)`: the narrowest envelope band whose squared envelope spectrum
    still carries every tested line, and how many shaft harmonics can meet the combs.

    The SES of a band B wide lives on [0, B] and falls like a triangle towards B; near B
    the local median collapses and the null no longer holds (white noise at 12 kHz, 750 Hz
    bands: 0 of 300 records called faulty at 2400 rpm, 34 at 2700, 168 at 3000). The
    highest window edge, `top_order fr (1 + search) + floor_halfwidth`, is therefore kept
    below 2/3 of the band width, where the triangle still stands at a third of its top."""
    edge = top_order * fr_max * (1 + settings.speed_search) + settings.floor_halfwidth_hz
    n_shaft = int(math.ceil(top_order * (1 + settings.speed_search))) + 1
    return max(settings.min_bandwidth_hz, 1.5 * edge), n_shaft
