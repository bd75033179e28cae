r"""Fault diagnosis by envelope analysis: which family of fault lines a recording shows,
with a p-value per family and a stated false-alarm rate.

Pipeline, with one set of settings for every record (`DiagnosisSettings`), fixed before
any record was scored (`experiments/cwru_diagnosis.py` shows how it predicts records held
out by fault size, load and position):

1. cepstrum pre-whitening (Randall & Smith's benchmark method): the spectrum's magnitude
   is flattened, which removes discrete components (shaft harmonics, electrical tones,
   gear mesh) and the transfer path, and leaves impulses as impulses. Without it the
   squared envelope spectrum of a healthy CWRU record shows discrete lines near 3 BPFI
   with 24 times the floor, and no noise-floor test can hold its false-alarm rate;
2. band selection by the kurtogram of the Tukey-tapered record (`taper`), restricted to
   bands at least `min_bandwidth_hz` wide within [`fmin_hz`, `fmax_fraction` fs];
3. the squared envelope spectrum (SES) of that band, raised-cosine band edges
   (`edge_fraction` of the band width each);
4. for each family, the outer race (BPFO), inner race (BPFI with sidebands at +-fr) and
   ball (2 BSF with sidebands at +-FTF), `harmonics` harmonics and the sidebands form a
   comb; the comb is stretched by one speed factor within +-`speed_search` (the rpm's
   error and the slip), and its statistic is tested against the SES noise floor
   (`_comb.py`: Monte Carlo null of Hann-correlated Gaussian spectra); so are the comb
   without its largest line and the first line alone, and the family's p-value is the
   comb's or, if larger, twice the smaller of those two (an intersection-union test:
   one discrete line that is not the bearing's, e.g. of electrical interference,
   cannot name a family unless it sits on its fundamental). Each method of `methods` gives a
   p-value; a family's p-value is the smallest, times the number of methods
   (Bonferroni);
5. decision: each family is tested at `alpha / 3` (Bonferroni over the three families),
   so that a record without bearing lines (Gaussian noise, or a healthy machine's shaft
   harmonics, which the combs leave out) is called faulty with probability at most
   `alpha`; the family with the smallest p-value among the significant ones names the
   fault, and "normal" when none is significant. A healthy bearing's own ball-pass
   vibration (varying compliance, at BPFO) is a real line and is not excluded.

??? cite "References"
    W. A. Smith, R. B. Randall, "Rolling element bearing diagnostics using the Case Western
    Reserve University data: a benchmark study", MSSP 64-65 (2015) 100-131.
    R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - a tutorial", MSSP 25
    (2011) 485-520.
"""

import dataclasses
import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..dynamics._geometry import BearingGeometry
from ..dynamics._plausible import ImplausibleInputWarning, outside
from ..signal._cepstrum import prewhiten
from ..signal._kurtogram import kurtogram, kurtogram_layout, tukey_window
from ..signal._med import med_filter
from ..signal._separation import discrete_random_separation
from ._comb import null_windows
from ._families import (
    FAMILIES,
    _comb_layout,
    _scales,
    _ses_power,
    _test_families,
    family_orders,
)
from ._methods import band_search, fitting_bands, ies_inputs, ies_test
from ._metrics import frequency_accuracy


METHODS = ("kurtogram", "full_band", "med", "band_search", "ies")


class DiagnosisSettings(eqx.Module):
    """Settings of `diagnose` (all static). The defaults are the project's one setting,
    used unchanged on every record.

    - `alpha`: the false-alarm rate per record (default 0.01: one healthy record in a
      hundred called faulty; `experiments/cwru_diagnosis.py` measures it on noise,
      simulated healthy bearings and the normal record).
    - `speed_search`: the comb's speed factor is searched within +-this (default 0.03:
      CWRU's hand-recorded rpm and the races' slip are within +-1 %, balls slip up to
      2 %, and a 2 % error of the stated rpm must not change the verdict).
    - `methods`: any of `"kurtogram"` (the kurtogram's band), `"full_band"` (the whole
      band `fmin_hz` to `fmax_fraction` fs) and `"med"` (minimum entropy deconvolution,
      `med_taps` taps, then the kurtogram's band of its output).
      `"band_search"`: each family tested in every band of the kurtogram's tree down to
      `band_search_level` (at least the lines' band width, inside [`fmin_hz`,
      `fmax_fraction` fs]), its smallest p-value times the number of
      bands (Bonferroni: the search over bands is paid for; 7 bands at 12 kHz and
      1730-1797 rpm, where the lines need 875 Hz). It looks for each family
      where its own lines are strongest instead of where the signal is most impulsive.
      `"ies"`: the squared cyclic spectral coherence (`spectral_coherence`, carriers
      `fs / ies_window` apart, default about 94 Hz) of every third carrier in
      [`fmin_hz`, `fmax_fraction` fs], each over its own median, averaged (a squared
      improved envelope spectrum): every carrier counts by the share of its power that
      is modulated, not by its power, so no band is chosen. Its null averages as many
      independent noise spectra as the record's own spread allows (`_ies_dof_index`:
      fewer where aperiodic impacts ring in several carriers), and a shaft harmonic
      counts as present at the same per-bin probability as for the other methods
      (`shaft_present_above`).
    - `drs`: remove the discrete part (`discrete_random_separation`, default frame)
      before the pre-whitening (default False; records of at least 5 frames, 0.85 s at
      12 kHz).
    - `null_draws`, `null_seed`: the Monte Carlo null's size and its PRNG seed (fixed:
      the same record gets the same p-values).
    """

    max_level: int = eqx.field(static=True, default=6)
    min_bandwidth_hz: float = eqx.field(static=True, default=750.0)
    fmin_hz: float = eqx.field(static=True, default=500.0)
    fmax_fraction: float = eqx.field(static=True, default=0.45)
    floor_halfwidth_hz: float = eqx.field(static=True, default=20.0)
    harmonics: int = eqx.field(static=True, default=3)
    prewhiten: bool = eqx.field(static=True, default=True)
    drs: bool = eqx.field(static=True, default=False)
    taper: float = eqx.field(static=True, default=0.02)
    edge_fraction: float = eqx.field(static=True, default=0.1)
    speed_search: float = eqx.field(static=True, default=0.03)
    scale_steps: int = eqx.field(static=True, default=401)
    alpha: float = eqx.field(static=True, default=0.01)
    methods: tuple = eqx.field(static=True, default=("kurtogram",))
    null_draws: int = eqx.field(static=True, default=2000)
    null_seed: int = eqx.field(static=True, default=0)
    med_taps: int = eqx.field(static=True, default=64)
    band_search_level: int = eqx.field(static=True, default=3)
    ies_window: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha must be in (0, 1), got {self.alpha!r}")
        if not 0 < self.speed_search < 0.2:
            raise ValueError(f"speed_search must be in (0, 0.2), got {self.speed_search!r}")
        if not self.methods or any(m not in METHODS for m in self.methods):
            raise ValueError(f"methods must be a non-empty tuple of {METHODS}, got "
                             f"{self.methods!r}")
        if not 0 <= self.taper < 0.5:
            raise ValueError(f"taper must be in [0, 0.5), got {self.taper!r}")
        if not 0 <= self.band_search_level <= self.max_level:
            raise ValueError(f"band_search_level must be in [0, max_level = "
                             f"{self.max_level}], got {self.band_search_level!r}")
        if self.null_draws < 100:
            raise ValueError(f"null_draws must be at least 100, got {self.null_draws!r}")


@dataclasses.dataclass(frozen=True)
class Diagnosis:
    """What `diagnose` found, with its evidence.

    - `fault`: one of `outer_race`, `inner_race`, `ball`, `normal`.
    - `fault_frequency_hz`: the measured first line of the named family (None for normal):
      its theoretical frequency times the fitted speed factor.
    - `theoretical_frequency_hz`: its kinematic value at the given shaft speed.
    - `p_values`: per family, the probability that a spectrum with no line at any of the
      comb's positions shows a comb as strong (adjusted for the speed search and the
      methods, not for the three families); `alpha`: the record's false-alarm rate. A
      family is significant when its p-value is below `alpha / 3`. It tests "no line
      at all there", not "no line of this family": a strong fault of one family makes
      the others significant too where their combs meet its harmonics (3 BPFO and
      2 BPFI differ by 0.7 %), so several significant families are not evidence of
      several faults. Values below ~1e-10 are extrapolated from the null's exponential
      tail and only rank; 0.0 is an underflow.
    - `significant`: the families below `alpha / 3`. The one of smallest p-value names
      the fault, preferring one whose speed factor is inside the search to one at its
      edge.
    - `scores`: the decision statistic in dB, `-10 log10 p` per family; "normal" scores
      the threshold `-10 log10 (alpha / 3)`.
    - `speed_scale`: the named family's fitted speed factor (1 for normal), and
      `line_deviation_percent` = 100 (speed_scale - 1): how far the lines sit from the
      theory at the stated speed. Evidence that can fail: a fault whose lines sit at the
      search's edge (+-3 %; `evidence[family]["at_search_edge"]`) is suspect: its lines
      may lie beyond, or be another family's.
    - `accuracy_percent`: the thesis's accuracy of measured against theoretical
      frequency. As the line is searched within +-`speed_search`, it is at least
      ~97 % by construction: kept for comparison with the thesis, it confirms nothing.
    - `method`: the method whose p-value named the fault.
    - `evidence`: per family, the statistic, p-value, fitted speed factor, the first
      line's measured and theoretical frequency, the method, each line's power over
      the local floor in dB (harmonics, then sidebands), and the parts of the p-value:
      `p_value_comb` (every line), `p_value_without_largest_line`, `p_value_first_line`
      (the p-value is the first, or twice the smaller of the other two when larger).
    - `band_hz`: the envelope band of `method`; `spectral_kurtosis`: the kurtogram's value.
    """

    fault: str
    fault_frequency_hz: float | None
    theoretical_frequency_hz: float | None
    accuracy_percent: float | None
    scores: dict
    evidence: dict
    band_hz: tuple
    spectral_kurtosis: float
    shaft_hz: float
    fs: float
    p_values: dict = dataclasses.field(default_factory=dict)
    significant: list = dataclasses.field(default_factory=list)
    alpha: float = 0.01
    speed_scale: float = 1.0
    line_deviation_percent: float = 0.0
    method: str | None = None

    def to_json(self) -> dict:
        return dataclasses.asdict(self) | {"band_hz": list(self.band_hz)}


def _band_and_whiten(x, fs, settings, min_band):
    """Mean removed, the discrete part removed (`settings.drs`), pre-whitened
    (`settings.prewhiten`), and the kurtogram (bands at least `min_band` Hz wide)."""
    x = x - jnp.mean(x)
    if settings.drs:
        x = discrete_random_separation(x, fs)[1]
    if settings.prewhiten:
        x = prewhiten(x)
    lo, hi, kg = _kurtogram_band(x, fs, settings, min_band)
    bands = {"kurtogram": (lo, hi),
             "full_band": (jnp.asarray(settings.fmin_hz),
                           jnp.asarray(settings.fmax_fraction * fs))}
    return x, kg, bands


def _diagnose_core(x, shaft_hz, orders, windows, fs, settings, min_band, n_shaft,
                   ies=None):
    """Per method and family: (log p, statistic, speed factor, line powers); the bands.
    `ies`: `ies_inputs`' `(alpha_max, nw, carriers, windows, counts)` for the "ies"
    method."""
    x, kg, bands = _band_and_whiten(x, fs, settings, min_band)
    df = fs / x.shape[-1]
    out = {"band": {}, "sk": kg.best_sk}
    for method in settings.methods:
        if method == "band_search":
            out[method], out["band"][method] = band_search(
                x, fs, df, shaft_hz, orders, windows, settings, min_band, n_shaft)
            continue
        if method == "ies":
            out[method], out["band"][method] = ies_test(x, fs, shaft_hz, orders, settings,
                                                        n_shaft, ies)
            continue
        y, lo, hi = _method_signal(x, fs, method, bands, settings, min_band)
        power = _ses_power(y, fs, lo, hi, settings.edge_fraction)
        out[method] = _test_families(power, df, shaft_hz, orders, windows, _scales(settings),
                                     n_shaft)
        out["band"][method] = jnp.stack([lo, hi])
    return out


def _method_signal(x, fs, method, bands, settings, min_band):
    """The signal a method analyses and its band: `x` and its kurtogram's or the full
    band, or for "med" the MED filter's output (of the Tukey-tapered record: untapered,
    MED locks onto the wrap-around impulse at the ends) and its own kurtogram's band."""
    if method == "med":
        y = med_filter(x * tukey_window(x.shape[-1], settings.taper),
                       settings.med_taps)[1]
        lo, hi, _ = _kurtogram_band(y, fs, settings, min_band)
        return y, lo, hi
    return (x, *bands[method])


def _kurtogram_band(x, fs, settings, min_band):
    kg = kurtogram(x, fs, max_level=settings.max_level, min_bandwidth=min_band,
                   fmin=settings.fmin_hz, fmax=settings.fmax_fraction * fs,
                   taper=settings.taper)
    return kg.best_lo, kg.best_hi, kg


_core_jit = eqx.filter_jit(_diagnose_core)


@eqx.filter_jit
def _core_batch(xs, speeds, orders, windows, fs, settings, min_band, n_shaft, ies=None):
    # lax.map, not vmap: each record's Monte Carlo null (draws x scales x lines) would be
    # held for the whole batch at once (0.8 GB per family for 24 records of 10 s).
    return jax.lax.map(lambda a: _diagnose_core(a[0], a[1], orders, windows, fs, settings,
                                                min_band, n_shaft, ies), (xs, speeds))


def _window_bins(fs, n, speeds, geometry, settings):
    """The combs' orders and the line-free null windows."""
    orders, _, hw, min_band, n_shaft = _comb_layout(fs, n, float(np.max(speeds)), geometry,
                                                    settings)
    n_lines = max(int(o.shape[0]) for o in orders.values())
    windows = jnp.asarray(null_windows(settings.null_draws, n_lines, hw, settings.null_seed))
    return orders, windows, snap_min_band(min_band, fs, settings.max_level), n_shaft


def snap_min_band(min_band, fs, max_level):
    """`min_band` moved to the middle of the gap between kurtogram band widths it falls in:
    the bands at least `min_band` wide (by their nominal widths) stay the eligible ones,
    and since the compiled diagnosis depends on `min_band` (it is static), records whose
    speeds differ a little share one compilation (without this, each CWRU record's rpm
    compiled its own: 13 compilations of 10-25 s in a quick run). The middle of the gap
    keeps the kurtogram's own test (`hi - lo >= min_band - 1e-9`, on widths computed to
    rounding) far from every width."""
    widths = sorted({width for _, width, _ in kurtogram_layout(fs, max_level)})
    below = [w for w in widths if w < min_band - 1e-9]
    above = [w for w in widths if w >= min_band - 1e-9]
    if not above:  # no band is wide enough: kept as it is (and refused downstream)
        return float(min_band)
    return 0.5 * (below[-1] + above[0]) if below else 0.5 * above[0]


def as_geometry(geometry) -> BearingGeometry:
    """A `BearingGeometry`, or the preset of that name (`BEARINGS`)."""
    if isinstance(geometry, str):
        from ..dynamics._presets import get_bearing

        return get_bearing(geometry)
    if not isinstance(geometry, BearingGeometry):
        raise TypeError(f"geometry must be a BearingGeometry or a preset name, got "
                        f"{type(geometry).__name__}")
    return geometry


def _check_lines(fs, n, shaft_hz, geometry, settings):
    """Every line `diagnose` reads (each family's comb, stretched by the speed search, with
    its floor window) must lie inside the envelope spectrum, and be resolvable."""
    orders, top_order, hw, min_band, _ = _comb_layout(fs, n, shaft_hz, geometry, settings)
    top = top_order * shaft_hz * (1 + settings.speed_search)
    limit = fs / 2 - settings.floor_halfwidth_hz
    if top > limit:
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the fault lines reach {top:.4g} Hz, above what fs = "
            f"{fs:g} Hz resolves ({limit:.4g} Hz): check the shaft speed (rpm, not Hz?) "
            f"and the sampling rate")
    if settings.fmax_fraction * fs - settings.fmin_hz < min_band:
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the fault lines reach {top:.4g} Hz: their envelope "
            f"band must be at least {min_band:.4g} Hz wide, and fs = {fs:g} Hz leaves "
            f"{settings.fmax_fraction * fs - settings.fmin_hz:.4g} Hz above "
            f"{settings.fmin_hz:g} Hz: record at a higher rate, or check the shaft speed")
    fmin, fmax = settings.fmin_hz, settings.fmax_fraction * fs
    snapped = snap_min_band(min_band, fs, settings.max_level)
    if not fitting_bands(fs, settings.max_level, snapped, fmin, fmax):
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the fault lines reach {top:.4g} Hz: their envelope "
            f"band must be at least {min_band:.4g} Hz wide, and no band of the kurtogram "
            f"(halves and thirds of 0-{fs / 2:g} Hz) that wide lies in [{fmin:g}, "
            f"{fmax:.4g}] Hz: record at a higher rate, or check the shaft speed")
    low = min(float(np.min(np.asarray(o))) for o in orders.values()) * shaft_hz
    df = fs / n
    if low < 3 * df or low / df < hw + 2:
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the lowest fault line ({low:.3g} Hz) is too close to "
            f"0 Hz for its noise-floor window ({hw} bins of {df:.3g} Hz): record longer, "
            f"or check the shaft speed")


def _warn_speed(shaft_hz):
    if note := outside("shaft speed", shaft_hz, 60.0):
        warnings.warn(note + " (rpm, not Hz?)", ImplausibleInputWarning, stacklevel=3)


def min_duration(settings) -> float:
    """The shortest record `diagnose` takes, in seconds: 8 bins in the noise floor's
    half-width (0.4 s at the default 20 Hz)."""
    return 8 / settings.floor_halfwidth_hz


def _validate(x, fs, shaft_hz, settings):
    if x.ndim != 1:
        raise ValueError(f"signal must be 1-D, got shape {x.shape}")
    if x.size < 64:
        raise ValueError(f"signal has {x.size} samples; diagnosis needs a record of at "
                         "least 64 (in practice seconds)")
    if not np.all(np.isfinite(x)):
        raise ValueError("signal contains NaN or inf")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"sampling rate fs must be a positive number, got {fs!r}")
    if not (math.isfinite(shaft_hz) and shaft_hz > 0):
        raise ValueError(f"shaft speed must be a positive number (Hz), got {shaft_hz!r}")
    if np.std(x) == 0:
        raise ValueError("signal is constant: nothing to diagnose")
    df = fs / x.shape[0]
    if x.shape[0] / fs < min_duration(settings):
        raise ValueError(
            f"record too short: {x.shape[0] / fs:.3g} s gives {df:.3g} Hz resolution; "
            f"need at least {min_duration(settings):.3g} s"
        )
    if settings.fmax_fraction * fs - settings.fmin_hz < settings.min_bandwidth_hz:
        raise ValueError(
            f"sampling rate fs = {fs:g} Hz is too low for envelope analysis: no band of "
            f"{settings.min_bandwidth_hz:g} Hz above {settings.fmin_hz:g} Hz below "
            f"{settings.fmax_fraction:g} fs"
        )


def diagnose(
    signal, fs: float, shaft_hz: float, geometry: BearingGeometry,
    settings: DiagnosisSettings = DiagnosisSettings(),
) -> Diagnosis:
    """Name the fault family of one recording, with a p-value per family.

    **Arguments:**

    - `signal`: acceleration, 1-D (any unit: the statistics are ratios).
    - `fs`: sampling rate in Hz.
    - `shaft_hz`: shaft speed in Hz (refined from the signal within +-`speed_search`).
    - `geometry`: the bearing's `BearingGeometry`, or a preset name (`BEARINGS`).
    - `settings`: `DiagnosisSettings`.

    **Returns:** a `Diagnosis`. A shaft speed whose lines fall outside the spectrum (above
    `fs / 2`, or too near 0 Hz for their noise-floor window) is a `ValueError`.
    """
    x = np.asarray(signal, dtype=float)
    geometry = as_geometry(geometry)
    _validate(x, float(fs), float(shaft_hz), settings)
    _warn_speed(float(shaft_hz))
    _check_lines(float(fs), x.shape[0], float(shaft_hz), geometry, settings)
    orders, windows, min_band, n_shaft = _window_bins(float(fs), x.shape[0],
                                                      [float(shaft_hz)], geometry, settings)
    ies = ies_inputs(float(fs), x.shape[0], [float(shaft_hz)], geometry, settings)
    out = _core_jit(jnp.asarray(x), jnp.asarray(float(shaft_hz)), orders, windows,
                    float(fs), settings, min_band, n_shaft, ies)
    return _assemble(jax.tree.map(np.asarray, out), float(fs), float(shaft_hz), geometry,
                     settings)


def diagnose_batch(signals, fs: float, shaft_hz, geometry: BearingGeometry,
                   settings: DiagnosisSettings = DiagnosisSettings()) -> list[Diagnosis]:
    """`diagnose` for a batch of recordings of one length, shape `(B, n)`, in one compiled
    call (a `lax.map` over the records). `shaft_hz` is a scalar or shape `(B,)`."""
    xs = np.asarray(signals, dtype=float)
    if xs.ndim != 2:
        raise ValueError(f"signals must have shape (batch, n), got {xs.shape}")
    speeds = np.broadcast_to(np.asarray(shaft_hz, dtype=float), xs.shape[:1])
    geometry = as_geometry(geometry)
    for x, s in zip(xs, speeds):
        _validate(x, float(fs), float(s), settings)
        _warn_speed(float(s))
        _check_lines(float(fs), x.shape[0], float(s), geometry, settings)
    orders, windows, min_band, n_shaft = _window_bins(float(fs), xs.shape[1], speeds,
                                                      geometry, settings)
    ies = ies_inputs(float(fs), xs.shape[1], speeds, geometry, settings)
    out = _core_batch(jnp.asarray(xs), jnp.asarray(speeds), orders, windows, float(fs),
                      settings, min_band, n_shaft, ies)
    out = jax.tree.map(np.asarray, out)
    return [_assemble(jax.tree.map(lambda a: a[i], out), float(fs), float(speeds[i]),
                      geometry, settings) for i in range(xs.shape[0])]


def _assemble(out, fs, shaft_hz, geometry, settings) -> Diagnosis:
    orders = {k: np.asarray(v) for k, v in family_orders(geometry, settings.harmonics).items()}
    n_methods = len(settings.methods)
    h = settings.harmonics
    evidence, log_p = {}, {}
    for fam in FAMILIES:
        best = min(settings.methods, key=lambda m: float(out[m][fam]["log_p"]))
        r = out[best][fam]

        def adjusted(key):  # Bonferroni over methods
            return min(0.0, float(r[key]) + math.log(n_methods))

        lp = adjusted("log_p")
        log_p[fam] = lp
        scale = float(r["scale"])
        # A line left out (on a shaft harmonic) has no power over the floor: None.
        lines_db = [float(v) if v > -300 else None for v in r["lines_db"]]
        evidence[fam] = {
            "p_value": math.exp(lp), "statistic": float(r["statistic"]), "method": best,
            "speed_scale": scale,
            "at_search_edge": abs(scale - 1) > 0.95 * settings.speed_search,
            "first_line_hz": float(orders[fam][0] * shaft_hz * scale),
            "theoretical_hz": float(orders[fam][0] * shaft_hz),
            "harmonics_db": lines_db[:h],
            "p_value_comb": math.exp(adjusted("log_p_comb")),
            "p_value_without_largest_line": math.exp(adjusted("log_p_without_largest")),
            "p_value_first_line": math.exp(adjusted("log_p_first")),
        }
        if best == "band_search":
            evidence[fam]["band_hz"] = [float(v) for v in out["band"][best][fam]]
        if len(lines_db) > h:
            evidence[fam]["sidebands_db"] = lines_db[h:]
            evidence[fam]["sideband_spacing_hz"] = float(
                (orders[fam][h + 1] - orders[fam][0]) * shaft_hz)
    level = settings.alpha / len(FAMILIES)
    scores = {fam: -10 * lp / math.log(10) for fam, lp in log_p.items()}
    scores["normal"] = -10 * math.log10(level)
    significant = [f for f in FAMILIES if log_p[f] < math.log(level)]
    # A family whose lines sit at the speed search's edge is suspect (its lines may lie
    # beyond, or be another family's harmonics): it names the fault only when no
    # significant family sits inside the search.
    inside = [f for f in significant if not evidence[f]["at_search_edge"]]
    fault = min(inside or significant, key=log_p.get) if significant else "normal"
    if fault == "normal":
        measured = theoretical = accuracy = method = None
        scale = 1.0
        method_band = settings.methods[0]
    else:
        ev = evidence[fault]
        measured, theoretical = ev["first_line_hz"], ev["theoretical_hz"]
        accuracy = float(frequency_accuracy(measured, theoretical))
        method = method_band = ev["method"]
        scale = ev["speed_scale"]
    band = out["band"][method_band]
    if isinstance(band, dict):  # band_search: a band per family (normal: its best)
        band = band[fault if fault != "normal" else
                    min(FAMILIES, key=lambda f: float(out[method_band][f]["log_p"]))]
    return Diagnosis(fault, measured, theoretical, accuracy, scores, evidence,
                     (float(band[0]), float(band[1])), float(out["sk"]), shaft_hz, fs,
                     p_values={f: math.exp(v) for f, v in log_p.items()},
                     significant=significant,
                     alpha=settings.alpha, speed_scale=scale,
                     line_deviation_percent=100 * (scale - 1), method=method)
