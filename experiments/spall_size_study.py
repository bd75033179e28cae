# %% [markdown]
# # The thesis's spall-size studies, and the theoretical fault frequencies
#
# 1. **Depth.** Outer- and inner-race spalls on the CWRU 6205 drive-end bearing at
#    1797 rpm, 0.002 rad wide, at nominal depths from 0.1 um to 3 mm (the thesis's 0.9, 1
#    and 3 mm among them): the fault line's amplitude in the squared envelope spectrum and
#    the RMS.
# 2. **Width.** The same at 1 mm nominal depth, widths 0.001-0.003 rad (the thesis's
#    range) and, for the trend, 0.01 and 0.03 rad.
# 3. **Fault-frequency tables** of every preset bearing (CWRU drive and fan end,
#    Paderborn 6203, FEMTO/PRONOSTIA): orders and Hz at each data set's speeds.
#
# Each study is one vmapped batch (`jb.simulate_degradation`: one compilation), without
# slip (its per-member draws would scatter a deterministic trend). Equal angles are
# shorter chords on the inner race (its radius is 34 % smaller). Where this model and
# the thesis part: the thesis lets a ball drop by the nominal depth whatever the spall's
# width; here a ball cannot drop deeper
# than the chord of the spall under its curvature (`effective_depth`), so above that cap
# the nominal depth changes nothing and the line grows with width instead.
#
#     python experiments/spall_size_study.py --out out/spall_size_study
#
# `--quick` (or `SMOKE_TEST=1`): 0.05 s simulations.

# %%
import argparse
import dataclasses
import json
import os
import pathlib
import time

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
RPM = 1797.0
FS = 48_000.0
BAND = (10_000.0, 20_000.0)  # the model's resonance band (about 15 kHz)
WIDTH_FOR_DEPTHS = 0.002  # rad
# From far below the cap at 0.002 rad (0.058 um on the outer race, 0.038 um on the inner)
# to the thesis's 0.9, 1 and 3 mm.
DEPTHS = (1e-9, 3e-9, 1e-8, 2e-8, 3e-8, 5e-8, 1e-7, 1e-6, 1e-4, 0.9e-3, 1e-3, 3e-3)  # m
DEPTH_FOR_WIDTHS = 1e-3  # m
# The thesis's 0.001-0.003 rad, then CWRU's 0.007" and 0.021" on the outer race
# (0.178 and 0.533 mm at its 23.5 mm ball-contact radius) and 0.03 rad.
WIDTHS = (0.001, 0.0015, 0.002, 0.0025, 0.003, 0.0076, 0.0227, 0.03)  # rad
SPEEDS_RPM = {  # the speeds each data set runs at
    "cwru-6205-de": (1797, 1772, 1750, 1730),
    "cwru-6203-fe": (1797, 1772, 1750, 1730),
    "paderborn-6203": (900, 1500),
    "femto-pronostia": (1800, 1650, 1500),
}


def _race_radius(kind, geometry):
    sign = 1 if kind == "outer" else -1
    return (geometry.pitch_diameter + sign * geometry.ball_diameter) / 2


def line_amplitude(acc, fs, f0):
    """The SES line at `f0`: the largest bin within max(1 %, 2 bins), in g^2. (Not over
    a floor: without slip or noise the simulated SES is all lines, and every bin scales
    with the spall alike.)"""
    f, a = jb.squared_envelope_spectrum(acc / jb.G, fs, BAND)
    f, a = np.asarray(f), np.asarray(a)
    half = max(0.01 * f0, 2 * fs / acc.shape[-1])
    near = np.abs(f - f0) <= half
    return float(a[near].max()) if near.any() else float("nan")


def sweep(kind, widths, depths, duration, key):
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry)
    # No slip: each member of the batch would get its own slip draw, whose scatter would
    # blur a trend that is deterministic in the model.
    model = dataclasses.replace(model, params=dataclasses.replace(model.params, slip=0.0))
    lengths = np.asarray(widths) * _race_radius(kind, geometry)
    res = jb.simulate_degradation(model, jb.OperatingConditions.from_rpm(RPM), lengths,
                                  np.asarray(depths), kind=kind, duration=duration, fs=FS,
                                  key=key, keep_signals=True)
    fr = RPM / 60
    f0 = float(geometry.bpfo(fr) if kind == "outer" else geometry.bpfi(fr))
    rows = []
    for i, (w, d) in enumerate(zip(widths, depths)):
        peak = line_amplitude(res.acceleration[i], FS, f0)
        rows.append({"kind": kind, "width_rad": float(w), "depth_m": float(d),
                     "effective_depth_m": float(res.effective_depth[i]),
                     "line_g2": peak, "line_db": float(10 * np.log10(peak)),
                     "rms_g": float(res.features["rms"][i]),
                     "kurtosis": float(res.features["kurtosis"][i]),
                     "ok": bool(res.ok[i]), "fault_hz": f0})
    return rows


def fault_frequency_tables():
    rows = []
    for name, speeds in SPEEDS_RPM.items():
        g = jb.get_bearing(name)
        orders = {"FTF": float(g.ftf(1.0)), "BSF": float(g.bsf(1.0)),
                  "BPFO": float(g.bpfo(1.0)), "BPFI": float(g.bpfi(1.0))}
        for rpm in speeds:
            fr = rpm / 60
            rows.append({"bearing": name, "rpm": rpm, "fr_hz": fr}
                        | {f"{k}_order": v for k, v in orders.items()}
                        | {f"{k}_hz": v * fr for k, v in orders.items()})
    return rows


def main(*, out=pathlib.Path("out/spall_size_study"), seed=0, quick=None, plot=True):
    jax.config.update("jax_enable_x64", True)
    quick = SMOKE_TEST if quick is None else quick
    duration = 0.05 if quick else 0.5
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    keys = jax.random.split(jax.random.key(seed), 2)
    studies = {}
    for i, kind in enumerate(("outer", "inner")):
        # the depth and the width studies in one batch: one compilation per kind (with
        # no slip and no noise, the key changes nothing)
        rows = sweep(kind, [WIDTH_FOR_DEPTHS] * len(DEPTHS) + list(WIDTHS),
                     list(DEPTHS) + [DEPTH_FOR_WIDTHS] * len(WIDTHS), duration, keys[i])
        studies[f"{kind}_depth"], studies[f"{kind}_width"] = rows[:len(DEPTHS)], \
            rows[len(DEPTHS):]
        print(f"{kind}: {time.perf_counter() - t0:.0f} s", flush=True)
    tables = fault_frequency_tables()
    md = [f"# Spall size studies (CWRU 6205 at {RPM:g} rpm, {duration:g} s at "
          f"{FS / 1000:g} kHz, band {BAND[0] / 1000:g}-{BAND[1] / 1000:g} kHz)", ""]
    for name, rows in studies.items():
        kind, what = name.split("_")
        md += [f"## {kind} race, {what}", "",
               "Effective depth: the drop of a ball into the spall, the smaller of the "
               "nominal depth and the chord depth under the ball's curvature.", "",
               "| width (rad) | nominal depth | effective depth | line (g^2) | "
               "line (dB re 1 g^2) | RMS (g) | kurtosis | ok |",
               "|---|---|---|---|---|---|---|---|"]
        md += [f"| {r['width_rad']:g} | {r['depth_m'] * 1e3:g} mm | "
               f"{r['effective_depth_m'] * 1e6:.4g} um | {r['line_g2']:.3g} | "
               f"{r['line_db']:.1f} | {r['rms_g']:.4f} | {r['kurtosis']:.2f} | "
               f"{r['ok']} |" for r in rows]
        md.append("")
    md += ["## Theoretical fault frequencies", "",
           "| bearing | rpm | fr (Hz) | FTF | BSF | BPFO | BPFI | FTF (Hz) | BSF (Hz) | "
           "BPFO (Hz) | BPFI (Hz) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['bearing']} | {r['rpm']} | {r['fr_hz']:.2f} | {r['FTF_order']:.4f} | "
           f"{r['BSF_order']:.4f} | {r['BPFO_order']:.4f} | {r['BPFI_order']:.4f} | "
           f"{r['FTF_hz']:.2f} | {r['BSF_hz']:.2f} | {r['BPFO_hz']:.2f} | "
           f"{r['BPFI_hz']:.2f} |" for r in tables]
    wall = time.perf_counter() - t0
    md += ["", f"Wall time {wall:.0f} s; jaxbearing {jb.__version__}, seed {seed}."]
    write_text(out / "results.md", "\n".join(md) + "\n")
    result = {"studies": studies, "fault_frequencies": tables, "duration_s": duration,
              "rpm": RPM, "fs": FS, "band_hz": BAND, "seed": seed, "wall_time_s": wall,
              "version": jb.__version__}
    write_text(out / "results.json", json.dumps(result, indent=2))
    if plot:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), constrained_layout=True)
        for kind, color in (("outer", "tab:blue"), ("inner", "tab:red")):
            d = studies[f"{kind}_depth"]
            axes[0].semilogx([r["depth_m"] * 1e3 for r in d],
                             [r["line_db"] for r in d], "o-", color=color,
                             label=f"{kind} race, {WIDTH_FOR_DEPTHS:g} rad")
            w = studies[f"{kind}_width"]
            axes[1].semilogx([r["width_rad"] for r in w],
                             [r["line_db"] for r in w], "o-", color=color,
                             label=f"{kind} race, {DEPTH_FOR_WIDTHS * 1e3:g} mm nominal")
        for x in (0.9, 1.0, 3.0):
            axes[0].axvline(x, color="0.6", lw=0.7, ls=":")
        axes[1].axvspan(0.001, 0.003, color="0.9", label="thesis widths")
        axes[0].set_xlabel("nominal spall depth (mm); dotted: the thesis's 0.9, 1, 3 mm")
        axes[1].set_xlabel("spall width (rad)")
        for ax in axes:
            ax.set_ylabel("SES line at the fault frequency (dB re 1 g$^2$)")
            ax.legend(fontsize=8)
        fig.suptitle(f"fault-line amplitude, CWRU 6205 at {RPM:g} rpm ({duration:g} s)")
        save_figure(fig, out / "spall_size.png", dpi=100)
        plt.close(fig)
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/spall_size_study"),
                    help="output folder (default out/spall_size_study)")
    ap.add_argument("--seed", type=int, default=0, help="PRNG seed of the slip draws "
                    "(default 0)")
    ap.add_argument("--quick", action="store_true",
                    help="0.05 s simulations instead of 0.5 s (also SMOKE_TEST=1)")
    ap.add_argument("--no-plot", action="store_true", help="skip the figure")
    a = ap.parse_args()
    main(out=a.out, seed=a.seed, quick=a.quick or None, plot=not a.no_plot)
