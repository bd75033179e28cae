r"""Diagnosis under variable speed: the families tested in the order domain.

Under a speed that changes, a fault line sweeps in frequency and no envelope spectrum
shows it. Computed order tracking fixes the angle instead of the time:

1. pre-whitening and the kurtogram's band, as in `diagnose` (the resonance that carries
   the impacts stays put in Hz whatever the speed);
2. the squared envelope of that band, in time;
3. resampled to a uniform shaft angle (`angular_resample`, with its anti-alias low-pass
   at the grid's Nyquist order where the shaft is slowest);
4. its spectrum in orders (Hann window), where each family's lines stand at fixed orders,
   tested exactly as in `diagnose` (`_comb.py`, the shaft at order 1, the speed factor
   now the error of the angle's scale and the slip).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np

from ..signal._envelope import analytic_signal
from ..signal._order import angle_from_speed, angular_resample
from ._comb import comb_window_bins, null_windows
from ._diagnose import (
    Diagnosis,
    DiagnosisSettings,
    _assemble,
    _band_and_whiten,
    _method_signal,
    _validate,
    as_geometry,
)
from ._families import FAMILIES, _scales, _test_families, family_orders, line_support


ORDER_METHODS = ("kurtogram", "full_band", "med")


def angle_from_profile(t_s, rpm, n: int, fs: float) -> np.ndarray:
    """Shaft angle (rad) at the `n` samples of a record sampled at `fs` Hz, from a speed
    profile: times `t_s` (s, increasing) and speeds `rpm`, interpolated linearly and
    integrated (`angle_from_speed`). The profile must cover the record."""
    t_s, rpm = np.asarray(t_s, float), np.asarray(rpm, float)
    if t_s.ndim != 1 or t_s.shape != rpm.shape or t_s.size < 2:
        raise ValueError(f"a speed profile needs at least two (t_s, rpm) rows of one shape, "
                         f"got {t_s.shape} and {rpm.shape}")
    if not (np.all(np.isfinite(t_s)) and np.all(np.isfinite(rpm))):
        raise ValueError("speed profile contains NaN or inf")
    if np.any(np.diff(t_s) <= 0):
        raise ValueError("speed profile times t_s must be strictly increasing")
    if np.any(rpm <= 0):
        raise ValueError("speed profile rpm must be positive throughout")
    t = np.arange(n) / fs
    if t_s[0] > t[0] + 1e-9 or t_s[-1] < t[-1] - 1e-9:
        raise ValueError(f"speed profile covers {t_s[0]:g}-{t_s[-1]:g} s, the record "
                         f"0-{t[-1]:g} s")
    return angle_from_speed(t, np.interp(t, t_s, rpm) / 60.0)


def _squared_envelope(x, fs, lo, hi, edge_fraction):
    return jnp.abs(analytic_signal(x, fs, (lo, hi), edge_fraction * (hi - lo))) ** 2


_whiten_jit = jax.jit(_band_and_whiten, static_argnums=(1, 2, 3))
_envelope_jit = jax.jit(_squared_envelope, static_argnums=(1, 4))
_test_jit = jax.jit(_test_families, static_argnums=(6,))
_method_jit = jax.jit(_method_signal, static_argnums=(1, 2, 4, 5))


def diagnose_order_domain(
    signal, fs: float, angle, geometry, settings: DiagnosisSettings = DiagnosisSettings(),
    *, samples_per_rev: int | None = None,
) -> Diagnosis:
    """Name the fault family of a recording made under variable speed.

    **Arguments:**

    - `signal`: acceleration, 1-D.
    - `fs`: sampling rate in Hz.
    - `angle`: the shaft angle (rad) at each sample, increasing: from a tacho or encoder
      (`angle_from_tacho`, NaN outside its pulses: those ends are dropped), or from a
      speed profile (`angle_from_profile`).
    - `geometry`, `settings`: as in `diagnose`.
    - `samples_per_rev`: the angle grid (default: the power of 2, at least 32, that
      keeps the highest line tested, stretched by the speed search, at the fastest speed
      below 0.8 of the anti-alias cut-off set at the slowest speed).

    **Returns:** a `Diagnosis` whose frequencies are orders times the mean shaft speed
    (`shaft_hz`), and whose `evidence` also gives each family's first line in orders.
    """
    x = np.asarray(signal, dtype=float)
    angle = np.asarray(angle, dtype=float)
    geometry = as_geometry(geometry)
    if unsupported := [m for m in settings.methods if m not in ORDER_METHODS]:
        raise ValueError(f"the order domain supports the methods {ORDER_METHODS}, not "
                         f"{unsupported}")
    if angle.shape != x.shape:
        raise ValueError(f"angle has shape {angle.shape}, the signal {x.shape}")
    finite = np.isfinite(angle)
    if finite.sum() < 64:
        raise ValueError("the shaft angle is known at fewer than 64 samples")
    first, last = int(np.argmax(finite)), len(angle) - int(np.argmax(finite[::-1]))
    mean_hz = float((angle[last - 1] - angle[first]) / (2 * np.pi) / ((last - 1 - first) / fs))
    _validate(x, float(fs), mean_hz, settings)
    orders = family_orders(geometry, settings.harmonics)
    top = max(float(np.max(np.asarray(o))) for o in orders.values())
    low = min(float(np.min(np.asarray(o))) for o in orders.values())
    speed = np.diff(angle[first:last]) * fs / (2 * np.pi)
    f_min, f_max = float(np.min(speed)), float(np.max(speed))
    if samples_per_rev is None:
        # angular_resample's anti-alias cut-off is 0.4 spr f_min Hz; the top line reaches
        # top (1 + search) f_max Hz: keep it below 0.8 of the cut-off.
        need = top * (1 + settings.speed_search) * (f_max / f_min) / 0.32
        samples_per_rev = max(32, 2 ** math.ceil(math.log2(need)))
    revs = (angle[last - 1] - angle[first]) / (2 * np.pi)
    if revs < 20:
        hint = (f" (a mean speed of {mean_hz * 60:.3g} rpm: a speed profile in Hz, not "
                "rpm?)" if mean_hz * 60 < 60 else "")
        raise ValueError(f"the record covers {revs:.3g} shaft revolution(s); order-domain "
                         f"diagnosis needs at least 20{hint}")
    min_band, n_shaft = line_support(top, f_max, settings)
    if settings.fmax_fraction * fs - settings.fmin_hz < min_band:
        raise ValueError(f"at {f_max * 60:g} rpm the fault lines need an envelope band "
                         f"{min_band:.4g} Hz wide; fs = {fs:g} Hz leaves "
                         f"{settings.fmax_fraction * fs - settings.fmin_hz:.4g} Hz")
    xw, kg, bands = _whiten_jit(jnp.asarray(x), float(fs), settings, min_band)
    # The floor window in orders: floor_halfwidth_hz at the mean speed.
    d_order = 1.0 / revs
    hw = comb_window_bins(d_order, 1.0, top, settings.speed_search,
                          settings.floor_halfwidth_hz / mean_hz)
    if (top * (1 + settings.speed_search) + hw * d_order > samples_per_rev / 2
            or low * (1 - settings.speed_search) < (hw + 2) * d_order):
        raise ValueError(f"samples_per_rev = {samples_per_rev} cannot hold the lines up to "
                         f"order {top:.3g} with their floor windows, or the record is too "
                         "short for them")
    n_lines = max(int(o.shape[0]) for o in orders.values())
    windows = jnp.asarray(null_windows(settings.null_draws, n_lines, hw, settings.null_seed))
    out = {"band": {}, "sk": kg.best_sk}
    for method in settings.methods:
        y, lo, hi = _method_jit(xw, float(fs), method, bands, settings, min_band)
        env2 = _envelope_jit(y, float(fs), lo, hi, settings.edge_fraction)
        _, e = angular_resample(env2, angle, samples_per_rev)
        e = e - jnp.mean(e)
        window = jnp.asarray(np.hanning(e.shape[0]))
        power = (jnp.abs(jnp.fft.rfft(e * window)) * 2.0 / jnp.sum(window)) ** 2
        df = samples_per_rev / e.shape[0]
        out[method] = _test_jit(power, df, 1.0, orders, windows, _scales(settings), n_shaft)
        out["band"][method] = jnp.stack([lo, hi])
    out = jax.tree.map(np.asarray, out)
    result = _assemble(out, float(fs), mean_hz, geometry, settings)
    for fam in FAMILIES:
        ev = result.evidence[fam]
        ev["first_line_order"] = ev["first_line_hz"] / mean_hz
        ev["theoretical_order"] = ev["theoretical_hz"] / mean_hz
    return result
