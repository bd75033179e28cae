"""Figures a vibration engineer reads: waveform and envelope spectrum with the fault
harmonic families marked."""

import numpy as np

from .._outputs import save_figure
from ..dynamics._geometry import BearingGeometry
from ..signal._envelope import envelope_spectrum


FAMILY_STYLE = {
    "bpfo": ("BPFO", "tab:red"),
    "bpfi": ("BPFI", "tab:blue"),
    "2bsf": ("2xBSF", "tab:green"),
    "fr": ("fr", "0.4"),
}


def default_band(fs: float, resonance_hz: float | None) -> tuple[float, float]:
    """Envelope band: one octave around the resonance when `fs` resolves it, else the
    upper part of the available band."""
    nyq = fs / 2
    if resonance_hz is not None and 1.4 * resonance_hz < nyq:
        return (resonance_hz / 1.4, 1.4 * resonance_hz)
    return (nyq / 4, 0.9 * nyq)


def plot_waveform_and_envelope(
    t, accel_g, fs: float, geometry: BearingGeometry, shaft_hz: float, *, band,
    fault: str = "none", title: str = "", harmonics: int = 5, fmax: float | None = None,
    path=None,
):
    """Two panels: the acceleration (g) and its envelope spectrum, with every harmonic of
    the fault family of `fault` up to `fmax` marked, and the first `harmonics` of the
    other families faintly. Saves to `path`."""
    import matplotlib.pyplot as plt

    accel_g = np.asarray(accel_g)
    freqs, amp = envelope_spectrum(accel_g, fs, band)
    amp = np.asarray(amp)
    ff = {k: float(v) for k, v in geometry.fault_frequencies(shaft_hz).items()}
    lines = {"bpfo": ff["bpfo"], "bpfi": ff["bpfi"], "2bsf": 2 * ff["bsf"], "fr": ff["fr"]}
    main = {"outer": "bpfo", "inner": "bpfi", "ball": "2bsf"}.get(fault)
    fmax = fmax or min(6 * max(lines.values()), fs / 2)

    fig, (ax_t, ax_f) = plt.subplots(2, 1, figsize=(10, 6.5), constrained_layout=True)
    span = slice(0, min(len(t), int(0.1 * fs)))
    ax_t.plot(np.asarray(t)[span], accel_g[span], lw=0.6, color="k")
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel("acceleration (g)")
    ax_t.set_title(title or "waveform (first 0.1 s)")
    keep = freqs <= fmax
    ax_f.plot(freqs[keep], amp[keep], lw=0.7, color="k")
    top = amp[keep][freqs[keep] > 5].max() if np.any(freqs[keep] > 5) else 1.0
    for family, f0 in lines.items():
        label, color = FAMILY_STYLE[family]
        strong = family == main
        n_marks = int(fmax // f0) if strong else harmonics
        for h in range(1, n_marks + 1):
            if h * f0 > fmax:
                break
            ax_f.axvline(h * f0, color=color, lw=1.2 if strong else 0.6,
                         ls="--" if strong else ":", alpha=0.9 if strong else 0.45,
                         label=f"{label} = {f0:.2f} Hz" if h == 1 else None)
        if strong and family == "bpfi":
            for side in (f0 - ff["fr"], f0 + ff["fr"]):
                ax_f.axvline(side, color=color, lw=0.6, ls="-.", alpha=0.7)
    ax_f.set_xlim(0, fmax)
    ax_f.set_ylim(0, 1.15 * top)
    ax_f.set_xlabel("frequency (Hz)")
    ax_f.set_ylabel("envelope amplitude (g)")
    ax_f.set_title(f"envelope spectrum, band {band[0]:.0f}-{band[1]:.0f} Hz, "
                   f"shaft {shaft_hz:.2f} Hz")
    ax_f.legend(loc="upper right", fontsize=8)
    if path is not None:
        save_figure(fig, path, dpi=120)
        plt.close(fig)
    return fig


FAMILY_OF = {"outer_race": "bpfo", "inner_race": "bpfi", "ball": "2bsf"}


def p_text(p: float) -> str:
    """A p-value for a label: two digits, and "< 1e-300" where it underflows to 0."""
    return "< 1e-300" if p == 0 else f"= {p:.2g}"


def draw_ses_panel(ax, signal, fs, geometry, diagnosis, *, fmax=None, harmonics=3,
                   title=None, prewhiten=True):
    """The squared envelope spectrum that `diagnose` tested, on `ax`: of the pre-whitened
    signal (`prewhiten`, as the default settings do) in `diagnosis.band_hz`, as power over
    its median in dB. The first `harmonics` lines of every family are marked where the
    fitted speed factor puts them (the named family bold, its sidebands dash-dotted), with
    each family's p-value in the legend."""
    from ..signal._cepstrum import prewhiten as _prewhiten
    from ..signal._envelope import squared_envelope_spectrum

    x = np.asarray(signal, float)
    if prewhiten:
        x = np.asarray(_prewhiten(x - x.mean()))
    freqs, amp = squared_envelope_spectrum(x, fs, diagnosis.band_hz)
    power = np.asarray(amp) ** 2
    fr = diagnosis.shaft_hz
    ff = {k: float(v) for k, v in geometry.fault_frequencies(fr).items()}
    lines = {"bpfo": ff["bpfo"], "bpfi": ff["bpfi"], "2bsf": 2 * ff["bsf"]}
    fmax = fmax or 3.3 * lines["bpfi"]
    keep = (freqs <= fmax) & (freqs > 2)
    db = 10 * np.log10(power[keep] / np.median(power[keep]))
    ax.plot(freqs[keep], db, lw=0.6, color="k")
    named = FAMILY_OF.get(diagnosis.fault)
    family_of = {"bpfo": "outer_race", "bpfi": "inner_race", "2bsf": "ball"}
    for family, f0 in lines.items():
        label, color = FAMILY_STYLE[family]
        strong = family == named
        ev = diagnosis.evidence.get(family_of[family], {})
        f0 = f0 * ev.get("speed_scale", 1.0)
        p = diagnosis.p_values.get(family_of[family])
        for h in range(1, harmonics + 1):
            ax.axvline(h * f0, color=color, lw=1.3 if strong else 0.7,
                       ls="--" if strong else ":", alpha=0.95 if strong else 0.6,
                       label=(f"{label} x{ev.get('speed_scale', 1.0):.4f} = {f0:.1f} Hz: "
                              f"p {p_text(p)}" if h == 1 and p is not None else None))
        if strong and family != "bpfo":
            spacing = ff["fr"] if family == "bpfi" else ff["ftf"]
            for side in (f0 - spacing, f0 + spacing):
                ax.axvline(side, color=color, lw=0.7, ls="-.", alpha=0.8)
    ax.set_xlim(0, fmax)
    ax.set_ylim(min(-5.0, db.min()), 1.1 * db.max() + 1)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("squared envelope spectrum (SES): power over its median (dB)")
    band = diagnosis.band_hz
    ax.set_title(title or f"{diagnosis.fault}; band {band[0]:.0f}-{band[1]:.0f} Hz",
                 fontsize=9)
    ax.legend(loc="upper right", fontsize=7,
              title=f"significant: p < alpha/3 = {diagnosis.alpha / 3:.2g}",
              title_fontsize=7)


def plot_diagnosis(signal, fs, geometry, diagnosis, *, title="", path=None):
    """Squared envelope spectrum with the harmonic families marked: why `diagnose` named
    what it named."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    ff = diagnosis.fault_frequency_hz
    verdict = (f"{diagnosis.fault} at {ff:.2f} Hz (theory {diagnosis.theoretical_frequency_hz:.2f}"
               f" Hz, speed factor {diagnosis.speed_scale:.4f})" if ff else diagnosis.fault)
    band = diagnosis.band_hz
    draw_ses_panel(ax, signal, fs, geometry, diagnosis,
                   title=f"{title}\n{verdict}; band {band[0]:.0f}-{band[1]:.0f} Hz "
                         f"(kurtogram SK {diagnosis.spectral_kurtosis:.2f})")
    if path is not None:
        save_figure(fig, path, dpi=120)
        plt.close(fig)
    return fig


def plot_order_diagnosis(signal, fs, angle, geometry, diagnosis, *, title="", path=None,
                         samples_per_rev=None):
    """The order spectrum that `diagnose_order_domain` tested: the squared envelope of the
    pre-whitened signal in `diagnosis.band_hz`, resampled to uniform shaft angle, as
    power over its median in dB against order, each family's first 3 lines marked at its
    fitted speed factor with its p-value."""
    import math

    import matplotlib.pyplot as plt

    from ..signal._cepstrum import prewhiten as _prewhiten
    from ..signal._envelope import analytic_signal
    from ..signal._order import angular_resample, order_spectrum

    x = np.asarray(signal, float)
    x = np.asarray(_prewhiten(x - x.mean()))
    env2 = np.abs(np.asarray(analytic_signal(x, fs, diagnosis.band_hz))) ** 2
    ff = {"bpfo": float(geometry.bpfo_order), "bpfi": float(geometry.bpfi_order),
          "2bsf": 2 * float(geometry.bsf_order)}
    top = 3.3 * ff["bpfi"]
    spr = samples_per_rev or max(64, 2 ** math.ceil(math.log2(4 * top)))
    _, e = angular_resample(env2, angle, spr)
    orders, amp = order_spectrum(e, spr)
    power = np.asarray(amp) ** 2
    keep = (orders > 0.3) & (orders <= top)
    db = 10 * np.log10(power[keep] / np.median(power[keep]))
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    ax.plot(orders[keep], db, lw=0.6, color="k")
    family_of = {"bpfo": "outer_race", "bpfi": "inner_race", "2bsf": "ball"}
    named = FAMILY_OF.get(diagnosis.fault)
    for family, o0 in ff.items():
        label, color = FAMILY_STYLE[family]
        ev = diagnosis.evidence.get(family_of[family], {})
        o0 = o0 * ev.get("speed_scale", 1.0)
        p = diagnosis.p_values.get(family_of[family])
        strong = family == named
        for h in (1, 2, 3):
            ax.axvline(h * o0, color=color, lw=1.3 if strong else 0.7,
                       ls="--" if strong else ":", alpha=0.95 if strong else 0.6,
                       label=(f"{label} x{ev.get('speed_scale', 1.0):.4f} = order {o0:.3f}: "
                              f"p {p_text(p)}" if h == 1 and p is not None else None))
    ax.set_xlabel("order (multiples of the shaft speed)")
    ax.set_ylabel("squared-envelope power over its median (dB)")
    band = diagnosis.band_hz
    ax.set_title(f"{title}\n{diagnosis.fault}; band {band[0]:.0f}-{band[1]:.0f} Hz, order "
                 "spectrum of the squared envelope (pre-whitened)", fontsize=9)
    ax.legend(loc="upper right", fontsize=7,
              title=f"significant: p < alpha/3 = {diagnosis.alpha / 3:.2g}", title_fontsize=7)
    if path is not None:
        save_figure(fig, path, dpi=120)
        plt.close(fig)
    return fig
