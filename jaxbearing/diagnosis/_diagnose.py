r"""Fault diagnosis by envelope analysis: which family of fault lines a recording shows.

Pipeline, with one set of settings for every record (`DiagnosisSettings`):

1. optional cepstrum pre-whitening (off by default);
2. band selection by the kurtogram, restricted to bands at least `min_bandwidth_hz`
   wide within [`fmin_hz`, `fmax_fraction` fs] (a band must be wide enough to carry the
   modulation, and away from the anti-alias roll-off);
3. the squared envelope spectrum (SES) of that band;
4. for each family, the outer race (BPFO), inner race (BPFI, sidebands at +-fr) and ball
   (2 BSF, sidebands at +-FTF): the line of largest SES within a slip tolerance of each
   harmonic and sideband, as a ratio to the median SES within +-`floor_halfwidth_hz`
   (its local floor), in dB;
5. decision: each family scores the dB ratio of its first line (harmonics and sidebands
   are reported as `evidence`; harmonics are not scored because 3 BPFO and 2 BPFI nearly
   coincide, 322 vs 324 Hz at 1797 rpm). "normal" scores the threshold
   `threshold_db`; the largest score names the fault.

??? cite "Reference"
    W. A. Smith, R. B. Randall, "Rolling element bearing diagnostics using the Case Western
    Reserve University data: a benchmark study", MSSP 64-65 (2015) 100-131.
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
from ..signal._envelope import envelope_spectrum, parabolic_shift
from ..signal._kurtogram import kurtogram
from ._metrics import frequency_accuracy


FAMILIES = ("outer_race", "inner_race", "ball")
LABELS = FAMILIES + ("normal",)


class DiagnosisSettings(eqx.Module):
    """Settings of `diagnose` (all static). The defaults are the project's one setting,
    used unchanged on every CWRU record (see `experiments/cwru_diagnosis.py`)."""

    max_level: int = eqx.field(static=True, default=6)
    min_bandwidth_hz: float = eqx.field(static=True, default=750.0)
    fmin_hz: float = eqx.field(static=True, default=500.0)
    fmax_fraction: float = eqx.field(static=True, default=0.45)
    slip_tolerance: float = eqx.field(static=True, default=0.01)
    floor_halfwidth_hz: float = eqx.field(static=True, default=20.0)
    harmonics: int = eqx.field(static=True, default=3)
    threshold_db: float = eqx.field(static=True, default=7.0)
    prewhiten: bool = eqx.field(static=True, default=False)


@dataclasses.dataclass(frozen=True)
class Diagnosis:
    """What `diagnose` found, with its evidence.

    - `fault`: one of `outer_race`, `inner_race`, `ball`, `normal`.
    - `fault_frequency_hz`: the measured line of the named family (None for normal).
    - `theoretical_frequency_hz`: its kinematic value at the given shaft speed.
    - `accuracy_percent`: the thesis's accuracy of the measured against the theoretical.
    - `scores`: dB per label (the decision statistic; "normal" is the threshold).
    - `evidence`: per family, the dB ratio of each harmonic and sideband, with the
      measured frequency of the first line.
    - `band_hz`: the envelope band; `spectral_kurtosis`: its kurtogram value.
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

    def to_json(self) -> dict:
        return dataclasses.asdict(self) | {"band_hz": list(self.band_hz)}


def family_lines(geometry: BearingGeometry):
    """Orders (multiples of fr) of each family's first line and its sideband spacing."""
    first = jnp.stack([geometry.bpfo_order, geometry.bpfi_order, 2 * geometry.bsf_order])
    side = jnp.stack([jnp.zeros(()), jnp.ones(()), geometry.cage_order])
    return first, side


def _line_ratio(freqs_df, amp, f0, tol, halfwidth_bins):
    """dB ratio of the largest line within tol*f0 (at least 1.5 bins) of f0 to the local
    median, and that line's frequency (parabolic refinement)."""
    df = freqs_df
    size = 2 * halfwidth_bins + 1
    k0 = jnp.round(f0 / df).astype(int)
    start = jnp.clip(k0 - halfwidth_bins, 1, amp.shape[-1] - size - 1)
    seg = jax.lax.dynamic_slice_in_dim(amp, start, size)
    f = (start + jnp.arange(size)) * df
    near = jnp.abs(f - f0) <= jnp.maximum(tol * f0, 1.5 * df)
    k = jnp.argmax(jnp.where(near, seg, -jnp.inf))
    peak = seg[k]
    floor = jnp.nanmedian(jnp.where(near, jnp.nan, seg))
    shift = parabolic_shift(*(amp[start + k + d] for d in (-1, 0, 1)))
    return 10 * jnp.log10(peak / floor), f[k] + shift * df


@eqx.filter_jit
def _diagnose_core(x, shaft_hz, orders, side_orders, fs, settings):
    if settings.prewhiten:
        x = prewhiten(x)
    kg = kurtogram(x, fs, max_level=settings.max_level,
                   min_bandwidth=settings.min_bandwidth_hz, fmin=settings.fmin_hz,
                   fmax=settings.fmax_fraction * fs)
    _, ses = envelope_spectrum(x, fs, (kg.best_lo, kg.best_hi), squared=True)
    df = fs / x.shape[-1]
    halfwidth = int(math.ceil(settings.floor_halfwidth_hz / df))
    tol = settings.slip_tolerance

    def ratio(f0):
        return _line_ratio(df, ses, f0, tol, halfwidth)

    h = jnp.arange(1, settings.harmonics + 1)
    first = orders * shaft_hz  # (3,)
    harm_db, harm_f = jax.vmap(jax.vmap(ratio))(first[:, None] * h[None, :])
    sides = first[:, None] + jnp.array([-1.0, 1.0])[None, :] * (side_orders * shaft_hz)[:, None]
    side_db, _ = jax.vmap(jax.vmap(ratio))(sides)
    return {"harmonics_db": harm_db, "first_hz": harm_f[:, 0], "sidebands_db": side_db,
            "band": jnp.stack([kg.best_lo, kg.best_hi]), "sk": kg.best_sk}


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
    """Every line `diagnose` reads (each family's harmonics and sidebands) must lie inside
    the envelope spectrum, away from its ends, and be resolvable."""
    orders, side = (np.asarray(a) for a in family_lines(geometry))
    top = float(np.max(orders * settings.harmonics + side)) * shaft_hz
    limit = fs / 2 - settings.floor_halfwidth_hz
    if top > limit:
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the fault lines reach {top:.4g} Hz, above what fs = "
            f"{fs:g} Hz resolves ({limit:.4g} Hz): check the shaft speed (rpm, not Hz?) "
            f"and the sampling rate")
    low = float(np.min(orders - side)) * shaft_hz
    df = fs / n
    if low < 3 * df:
        raise ValueError(
            f"at {shaft_hz * 60:g} rpm the lowest fault line ({low:.3g} Hz) is within 3 "
            f"bins ({df:.3g} Hz each) of 0 Hz: record longer, or check the shaft speed")


def _warn_speed(shaft_hz):
    if note := outside("shaft speed", shaft_hz, 60.0):
        warnings.warn(note + " (rpm, not Hz?)", ImplausibleInputWarning, stacklevel=3)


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
    if df > settings.floor_halfwidth_hz / 8:
        raise ValueError(
            f"record too short: {x.shape[0] / fs:.3g} s gives {df:.3g} Hz resolution; "
            f"need at least {8 / settings.floor_halfwidth_hz:.3g} s"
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
    """Name the fault family of one recording.

    **Arguments:**

    - `signal`: acceleration, 1-D (any unit: the scores are ratios).
    - `fs`: sampling rate in Hz.
    - `shaft_hz`: shaft speed in Hz.
    - `geometry`: the bearing's `BearingGeometry`, or a preset name (`BEARINGS`).
    - `settings`: `DiagnosisSettings`.

    **Returns:** a `Diagnosis`. A shaft speed whose lines fall outside the spectrum (above
    `fs / 2`, or within 3 bins of 0 Hz) is a `ValueError`.
    """
    x = np.asarray(signal, dtype=float)
    geometry = as_geometry(geometry)
    _validate(x, float(fs), float(shaft_hz), settings)
    _check_lines(float(fs), x.shape[0], float(shaft_hz), geometry, settings)
    _warn_speed(float(shaft_hz))
    orders, side_orders = family_lines(geometry)
    out = _diagnose_core(jnp.asarray(x), jnp.asarray(float(shaft_hz)), orders, side_orders,
                         float(fs), settings)
    return _assemble(jax.tree.map(np.asarray, out), float(fs), float(shaft_hz), geometry,
                     settings)


def diagnose_batch(signals, fs: float, shaft_hz, geometry: BearingGeometry,
                   settings: DiagnosisSettings = DiagnosisSettings()) -> list[Diagnosis]:
    """`diagnose` for a batch of recordings of one length, shape `(B, n)`, in one vmapped,
    compiled call. `shaft_hz` is a scalar or shape `(B,)`."""
    xs = np.asarray(signals, dtype=float)
    if xs.ndim != 2:
        raise ValueError(f"signals must have shape (batch, n), got {xs.shape}")
    speeds = np.broadcast_to(np.asarray(shaft_hz, dtype=float), xs.shape[:1])
    geometry = as_geometry(geometry)
    for x, s in zip(xs, speeds):
        _validate(x, float(fs), float(s), settings)
        _check_lines(float(fs), x.shape[0], float(s), geometry, settings)
        _warn_speed(float(s))
    orders, side_orders = family_lines(geometry)
    out = jax.vmap(lambda x, s: _diagnose_core(x, s, orders, side_orders, float(fs),
                                               settings))(jnp.asarray(xs), jnp.asarray(speeds))
    out = jax.tree.map(np.asarray, out)
    return [_assemble(jax.tree.map(lambda a: a[i], out), float(fs), float(speeds[i]),
                      geometry, settings) for i in range(xs.shape[0])]


def _assemble(out, fs, shaft_hz, geometry, settings) -> Diagnosis:
    orders, side_orders = (np.asarray(a) for a in family_lines(geometry))
    scores = {fam: float(out["harmonics_db"][i, 0]) for i, fam in enumerate(FAMILIES)}
    scores["normal"] = settings.threshold_db
    fault = max(scores, key=scores.get)
    evidence = {}
    for i, fam in enumerate(FAMILIES):
        evidence[fam] = {
            "first_line_hz": float(out["first_hz"][i]),
            "theoretical_hz": float(orders[i] * shaft_hz),
            "harmonics_db": [float(v) for v in out["harmonics_db"][i]],
        }
        if side_orders[i] > 0:
            evidence[fam]["sidebands_db"] = [float(v) for v in out["sidebands_db"][i]]
            evidence[fam]["sideband_spacing_hz"] = float(side_orders[i] * shaft_hz)
    if fault == "normal":
        measured = theoretical = accuracy = None
    else:
        i = FAMILIES.index(fault)
        measured = float(out["first_hz"][i])
        theoretical = float(orders[i] * shaft_hz)
        accuracy = float(frequency_accuracy(measured, theoretical))
    return Diagnosis(fault, measured, theoretical, accuracy, scores, evidence,
                     (float(out["band"][0]), float(out["band"][1])), float(out["sk"]),
                     shaft_hz, fs)
