# %% [markdown]
# # Diagnosis of every CWRU record, and simulated against measured signatures
#
# Runs `jaxbearing.diagnose`, with its one default setting, on every CWRU record in the
# data folder. Writes a table (record, true label, predicted label, measured and
# theoretical frequency of the true family, the thesis's accuracy, scores) as CSV and
# Markdown, and a grid of squared envelope spectra with the families marked. Then, for an
# outer- and an inner-race record at 0 hp, it simulates the same bearing at the record's
# speed with the dynamics core and compares waveforms and envelope spectra side by side.
# The model's resonance is placed in the band the kurtogram chose on the measured record.
#
#     python experiments/cwru_diagnosis.py --data ../shared/data --out out/cwru_diagnosis
#
# `SMOKE_TEST=1` uses three records and 0.5 s simulations (used by the tests).

# %%
import argparse
import csv
import json
import os
import pathlib

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import atomic_path, save_figure, write_text  # noqa: E402
from jaxbearing.diagnosis._diagnose import LABELS  # noqa: E402
from jaxbearing.plot import draw_ses_panel  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
COMPARE = ("12k_Drive_End_OR007@6_0_130.mat", "12k_Drive_End_IR007_0_105.mat")
SPALL_IN = 0.007  # CWRU's 0.007 in. EDM faults


def _records(data: pathlib.Path) -> list[pathlib.Path]:
    paths = sorted((data / "cwru").glob("*/*.mat"))
    if not paths:
        raise FileNotFoundError(f"no CWRU .mat files under {data / 'cwru'}")
    if SMOKE_TEST:
        keep = {"normal_0_97.mat", *COMPARE}
        paths = [p for p in paths if p.name in keep]
    return paths


def diagnose_all(data: pathlib.Path):
    rows, results = [], []
    for path in _records(data):
        rec = jb.load_cwru(path)
        geometry = jb.get_bearing(rec.bearing)
        res = jb.diagnose(rec.signal, rec.fs, rec.shaft_hz, geometry)
        true = rec.label
        ev = res.evidence.get(true)
        row = {
            "record": path.name, "number": rec.extra["number"], "fs_hz": rec.fs,
            "rpm": rec.rpm, "load_hp": rec.extra["load_hp"], "true": true,
            "predicted": res.fault, "correct": res.fault == true,
            "band_lo_hz": res.band_hz[0], "band_hi_hz": res.band_hz[1],
            "measured_hz": ev["first_line_hz"] if ev else None,
            "theoretical_hz": ev["theoretical_hz"] if ev else None,
            "accuracy_percent": (float(jb.frequency_accuracy(ev["first_line_hz"],
                                                             ev["theoretical_hz"]))
                                 if ev else None),
        } | {f"score_{k}_db": v for k, v in res.scores.items()}
        rows.append(row)
        results.append((path, rec, geometry, res))
    return rows, results


def simulate_like(rec: jb.Recording, band, duration, key):
    """The dynamics core at the record's speed, with the CWRU spall size and the model's
    resonance at the centre of the measured band."""
    geometry = jb.get_bearing(rec.bearing)
    race_radius = (float(geometry.pitch_diameter) + {"outer_race": 1, "inner_race": -1}[
        rec.label] * float(geometry.ball_diameter)) / 2
    width = SPALL_IN * 0.0254 / race_radius
    fault = {"outer_race": jb.OuterRaceFault, "inner_race": jb.InnerRaceFault}[rec.label](
        width=width, depth=0.011 * 0.0254)
    params = jb.ModelParameters.for_bearing(geometry).with_resonance(0.5 * sum(band))
    model = jb.BearingModel(geometry, params, (fault,))
    return jb.simulate(model, jb.OperatingConditions.from_rpm(rec.rpm), duration=duration,
                       fs=rec.fs, key=key)


def main(*, data=pathlib.Path("../shared/data"), out=pathlib.Path("out/cwru_diagnosis"),
         seed: int = 0, sim_duration: float = 1.0, plot: bool = True) -> dict:
    jax.config.update("jax_enable_x64", True)
    if SMOKE_TEST:
        sim_duration = 0.5  # the shortest record `diagnose` accepts is 0.4 s
    out.mkdir(parents=True, exist_ok=True)
    rows, results = diagnose_all(pathlib.Path(data))
    with atomic_path(out / "diagnosis.csv") as tmp, tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    summary = {}
    for label in ("inner_race", "outer_race", "ball", "normal"):
        sel = [r for r in rows if r["true"] == label]
        if sel:
            summary[label] = {"records": len(sel), "correct": sum(r["correct"] for r in sel),
                              "predicted": {p: sum(r["predicted"] == p for r in sel)
                                            for p in LABELS}}

    def fmt(v, spec):
        return "-" if v is None else format(v, spec)

    md = ["| record | rpm | true | predicted | band (Hz) | measured (Hz) | theory (Hz) | "
          "accuracy (%) | outer / inner / ball (dB) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = "" if r["correct"] else " (wrong)"
        md.append(
            f"| {r['record']} | {r['rpm']:g} | {r['true']} | {r['predicted']}{mark} | "
            f"{r['band_lo_hz']:.0f}-{r['band_hi_hz']:.0f} | {fmt(r['measured_hz'], '.2f')} | "
            f"{fmt(r['theoretical_hz'], '.2f')} | {fmt(r['accuracy_percent'], '.2f')} | "
            f"{r['score_outer_race_db']:.1f} / {r['score_inner_race_db']:.1f} / "
            f"{r['score_ball_db']:.1f} |")
    md.append("")
    for label, s in summary.items():
        md.append(f"- {label}: {s['correct']} of {s['records']} right; predicted "
                  + ", ".join(f"{k} {v}" for k, v in s["predicted"].items() if v))

    # Simulated against measured, side by side.
    comparisons = {}
    keys = jax.random.split(jax.random.key(seed), len(COMPARE))
    chosen = [(p, rec, g, res) for p, rec, g, res in results if p.name in COMPARE]
    for (path, rec, geometry, res), key in zip(chosen, keys):
        sim = simulate_like(rec, res.band_hz, sim_duration, key)
        sim_res = jb.diagnose(sim.acceleration, rec.fs, rec.shaft_hz, geometry)
        fam = rec.label
        comparisons[path.name] = {
            "measured": {"fault": res.fault, "line_hz": res.evidence[fam]["first_line_hz"],
                         "band_hz": res.band_hz},
            "simulated": {"fault": sim_res.fault,
                          "line_hz": sim_res.evidence[fam]["first_line_hz"],
                          "band_hz": sim_res.band_hz},
            "theoretical_hz": res.evidence[fam]["theoretical_hz"],
            "simulated_accuracy_percent": float(jb.frequency_accuracy(
                sim_res.evidence[fam]["first_line_hz"], res.evidence[fam]["theoretical_hz"])),
            "measured_accuracy_percent": float(jb.frequency_accuracy(
                res.evidence[fam]["first_line_hz"], res.evidence[fam]["theoretical_hz"])),
        }
        comparisons[path.name]["_signals"] = (rec, res, sim, sim_res, geometry)
    md.append("\nSimulated against measured (model resonance at the measured band centre):\n")
    md.append("| record | theory (Hz) | measured line (Hz) | accuracy (%) | simulated line "
              "(Hz) | accuracy (%) | simulated diagnosis |")
    md.append("|---|---|---|---|---|---|---|")
    for name, c in comparisons.items():
        md.append(f"| {name} | {c['theoretical_hz']:.2f} | {c['measured']['line_hz']:.2f} | "
                  f"{c['measured_accuracy_percent']:.2f} | {c['simulated']['line_hz']:.2f} | "
                  f"{c['simulated_accuracy_percent']:.2f} | {c['simulated']['fault']} |")
    write_text(out / "diagnosis.md", "\n".join(md) + "\n")

    if plot:
        n = len(results)
        cols = 5
        nrows = int(np.ceil(n / cols))
        fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 2.8 * nrows),
                                 constrained_layout=True, squeeze=False)
        for ax, (path, rec, geometry, res) in zip(axes.ravel(), results):
            draw_ses_panel(ax, rec.signal, rec.fs, geometry, res,
                           title=f"{path.stem.replace('12k_Drive_End_', '')}: "
                                 f"{rec.label} -> {res.fault}")
            ax.legend().set_visible(False)
            ax.set_yticks([])
        for ax in axes.ravel()[n:]:
            ax.axis("off")
        fig.suptitle("CWRU drive end: squared envelope spectra, kurtogram band; "
                     "red BPFO, blue BPFI, green 2xBSF (bold: named family)")
        save_figure(fig, out / "envelope_grid.png", dpi=80)
        plt.close(fig)
        fig, axes = plt.subplots(len(comparisons), 2, figsize=(13, 3.4 * len(comparisons)),
                                 constrained_layout=True, squeeze=False)
        for row, (name, c) in zip(axes, comparisons.items()):
            rec, res, sim, sim_res, geometry = c["_signals"]
            span = int(0.1 * rec.fs)
            t = np.arange(span) / rec.fs
            meas = rec.signal[:span] / np.max(np.abs(rec.signal[:span]))
            simu = np.asarray(sim.acceleration_g[:span])
            simu = simu / np.max(np.abs(simu))
            row[0].plot(t, meas, lw=0.5, color="k", label="measured")
            row[0].plot(t, simu - 2.2, lw=0.5, color="tab:red", label="simulated (offset)")
            row[0].set_title(f"{name}: waveforms, each normalised", fontsize=9)
            row[0].set_xlabel("time (s)")
            row[0].legend(fontsize=7, loc="upper right")
            for x, r, color, lab in ((rec.signal, res, "k", "measured"),
                                     (np.asarray(sim.acceleration), sim_res, "tab:red",
                                      "simulated")):
                f, a = jb.squared_envelope_spectrum(x, rec.fs, r.band_hz)
                a = np.asarray(a)
                keep = (f > 2) & (f < 550)
                row[1].plot(f[keep], a[keep] / a[keep].max(), lw=0.6, color=color, label=lab,
                            alpha=0.8)
            f0 = c["theoretical_hz"]
            for h in (1, 2, 3):
                row[1].axvline(h * f0, color="tab:blue", ls="--", lw=0.7)
            row[1].set_title(f"squared envelope spectra (normalised); dashed: 1-3 x "
                             f"{f0:.2f} Hz", fontsize=9)
            row[1].set_xlabel("frequency (Hz)")
            row[1].legend(fontsize=7)
        save_figure(fig, out / "simulated_vs_measured.png", dpi=90)
        plt.close(fig)
    for c in comparisons.values():
        c.pop("_signals")
    result = {"rows": rows, "summary": summary, "comparisons": comparisons,
              "settings": {k: getattr(jb.DiagnosisSettings(), k) for k in (
                  "max_level", "min_bandwidth_hz", "fmin_hz", "fmax_fraction",
                  "slip_tolerance", "floor_halfwidth_hz", "threshold_db", "prewhiten")}}
    write_text(out / "diagnosis.json", json.dumps(result, indent=2))
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Diagnose every CWRU record.")
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")))
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/cwru_diagnosis"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args()
    main(data=a.data, out=a.out, seed=a.seed, plot=not a.no_plot)
    print((a.out / "diagnosis.md").read_text())
