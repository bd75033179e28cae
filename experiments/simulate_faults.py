# %% [markdown]
# # Simulated fault signatures of the CWRU 6205 drive-end bearing
#
# Simulates a healthy bearing and outer-race, inner-race and ball spalls at 1797 rpm
# (CWRU's 0 hp speed) with the project's default parameters, and a 20 -> 30 Hz speed
# ramp. Writes a table (JSON and Markdown) of the measured envelope-spectrum line against
# theory with the thesis's accuracy measure, a grid of waveforms and envelope spectra, and
# the order spectrum of the ramp.
#
#     python experiments/simulate_faults.py --out out/simulate_faults
#
# `SMOKE_TEST=1` shrinks everything (used by the tests).

# %%
import argparse
import json
import os
import pathlib

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
RESONANCE_BAND = (10_000.0, 20_000.0)


def _faults():
    return {
        "none": (),
        "outer": (jb.OuterRaceFault(width=0.03, depth=5e-6),),
        "inner": (jb.InnerRaceFault(width=0.03, depth=5e-6),),
        "ball": (jb.BallFault(width=0.1, depth=5e-6),),
    }


def main(*, seed: int = 0, duration: float = 1.0, rpm: float = 1797.0, fs: float = 48_000.0,
         out: pathlib.Path = pathlib.Path("out/simulate_faults"), plot: bool = True) -> dict:
    jax.config.update("jax_enable_x64", True)
    if SMOKE_TEST:
        duration = 0.05
    out.mkdir(parents=True, exist_ok=True)
    key = jax.random.key(seed)
    geometry = jb.get_bearing("cwru-6205-de")
    fr = rpm / 60.0
    theory = {"outer": float(geometry.bpfo(fr)), "inner": float(geometry.bpfi(fr)),
              "ball": 2 * float(geometry.bsf(fr))}
    operating = jb.OperatingConditions.from_rpm(rpm)
    rows, signals = [], {}
    keys = jax.random.split(key, 5)
    for (kind, faults), k in zip(_faults().items(), keys):
        model = jb.BearingModel.default(geometry, faults=faults)
        sig = jb.simulate(model, operating, duration=duration, fs=fs, key=k)
        signals[kind] = sig
        f, a = jb.envelope_spectrum(sig.acceleration, fs, RESONANCE_BAND)
        peak_f, peak_a = (float(v) for v in jb.peak_in_band(f, a, 50.0, 500.0))
        x = np.asarray(sig.acceleration_g)
        row = {"fault": kind, "rms_g": float(np.sqrt(np.mean(x**2))),
               "kurtosis": float(np.mean((x - x.mean()) ** 4) / np.var(x) ** 2),
               "largest_line_hz": peak_f, "largest_line_g": peak_a / jb.G}
        if kind in theory:
            row["theoretical_hz"] = theory[kind]
            row["accuracy_percent"] = float(jb.frequency_accuracy(peak_f, theory[kind]))
        rows.append(row)

    # Non-stationary: a speed ramp, order-tracked with the exact shaft angle.
    ramp = jb.OperatingConditions.ramp(20.0, 30.0, 0.0, duration)
    model = jb.BearingModel.default(geometry, faults=_faults()["outer"])
    sig_ramp = jb.simulate(model, ramp, duration=duration, fs=fs, key=keys[4])
    env = jb.envelope(sig_ramp.acceleration, fs, RESONANCE_BAND)
    _, x_ang = jb.angular_resample(env, ramp.shaft_angle(sig_ramp.t), samples_per_rev=64)
    x_ang = np.asarray(x_ang) - np.mean(x_ang)
    pad = 8 * len(x_ang)
    order_spec = np.abs(np.fft.rfft(x_ang * np.hanning(len(x_ang)), pad))
    orders = np.fft.rfftfreq(pad, 1 / 64)
    sel = (orders > 2) & (orders < 6)
    ramp_order = float(orders[sel][np.argmax(order_spec[sel])])
    result = {"rpm": rpm, "fs": fs, "duration_s": duration, "seed": seed, "rows": rows,
              "ramp": {"speed_hz": [20.0, 30.0], "measured_order": ramp_order,
                       "bpfo_order": float(geometry.bpfo_order)}}
    write_text(out / "results.json", json.dumps(result, indent=2))
    lines = ["| fault | RMS (g) | kurtosis | largest line 50-500 Hz | theory (Hz) | accuracy (%) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['fault']} | {r['rms_g']:.3f} | {r['kurtosis']:.2f} | "
                     f"{r['largest_line_hz']:.2f} | {r.get('theoretical_hz', float('nan')):.2f}"
                     f" | {r.get('accuracy_percent', float('nan')):.3f} |")
    lines.append(f"\nSpeed ramp 20 -> 30 Hz: order of the largest line {ramp_order:.4f}, "
                 f"BPFO order {float(geometry.bpfo_order):.4f}.")
    write_text(out / "results.md", "\n".join(lines) + "\n")

    if plot:
        fig, axes = plt.subplots(4, 2, figsize=(12, 11), constrained_layout=True)
        marks = {"outer": theory["outer"], "inner": theory["inner"], "ball": theory["ball"]}
        for i, (kind, sig) in enumerate(signals.items()):
            n_show = int(0.05 * fs)
            axes[i, 0].plot(np.asarray(sig.t)[:n_show], np.asarray(sig.acceleration_g)[:n_show],
                            lw=0.5, color="k")
            axes[i, 0].set_ylabel(f"{kind}\naccel. (g)")
            f, a = jb.envelope_spectrum(sig.acceleration_g, fs, RESONANCE_BAND)
            keep = f < 600
            axes[i, 1].plot(f[keep], np.asarray(a)[keep], lw=0.7, color="k")
            if kind in marks:
                for h in range(1, 4):
                    axes[i, 1].axvline(h * marks[kind], color="tab:red", ls="--", lw=0.8)
            axes[i, 1].set_ylabel("envelope (g)")
        axes[-1, 0].set_xlabel("time (s)")
        axes[-1, 1].set_xlabel("frequency (Hz); dashed: 1-3x the fault frequency")
        fig.suptitle(f"simulated CWRU 6205 at {rpm:g} rpm (band 10-20 kHz)")
        save_figure(fig, out / "signatures.png", dpi=110)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
        ax.plot(orders[orders < 12], order_spec[orders < 12], color="k", lw=0.7)
        for h in range(1, 4):
            ax.axvline(h * float(geometry.bpfo_order), color="tab:red", ls="--", lw=0.8)
        ax.set_xlabel("order (multiples of shaft speed)")
        ax.set_ylabel("envelope order spectrum")
        ax.set_title("outer-race spall under a 20 -> 30 Hz ramp: one line at the BPFO order")
        save_figure(fig, out / "ramp_order_spectrum.png", dpi=110)
        plt.close(fig)
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Simulated fault signatures (CWRU 6205).")
    ap.add_argument("--seed", type=int, default=0,
                    help="PRNG seed of the slip and noise draws (default: %(default)s)")
    ap.add_argument("--duration", type=float, default=1.0,
                    help="simulated seconds per fault (default: %(default)s)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/simulate_faults"),
                    help="output folder (default: %(default)s)")
    ap.add_argument("--no-plot", action="store_true", help="skip the figures")
    ap.add_argument("--quick", action="store_true",
                    help="smoke sizes (also SMOKE_TEST=1)")
    a = ap.parse_args()
    SMOKE_TEST = SMOKE_TEST or a.quick
    res = main(seed=a.seed, duration=a.duration, out=a.out, plot=not a.no_plot)
    print((a.out / "results.md").read_text())
