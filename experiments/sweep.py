# %% [markdown]
# # A batched sweep: shaft speed x radial load x spall width, in one batched call
#
# The way a researcher explores the model: every combination of a grid of operating points
# and fault sizes is one member of a batch, simulated by one compiled
# `jb.simulate_batch` (one compilation, whatever the grid's size; each member a column of
# one ODE). The CWRU 6205 drive-end
# bearing, default parameters, an outer-race spall of 5 um nominal depth, slip on with
# one shared draw (common random numbers: members differ by speed, load and spall alone),
# no sensor noise. The ball's curvature caps the drop in a narrow spall, so the narrower
# widths are also shallower: each row states the effective depth. For each member: the
# RMS (g), the kurtosis (3 for a Gaussian) and the squared-envelope line at the member's
# own BPFO (g^2, the largest bin within max(1 %, 2 bins) of it, in the 10-20 kHz resonance
# band; the quick run's 0.05 s gives 20 Hz bins, so its "line" is a band maximum). Failed
# members (a result code other than successful) are reported and left out of the figure,
# never silently.
#
#     python experiments/sweep.py --out out/sweep
#
# `--quick` (or `SMOKE_TEST=1`): a 2 x 2 x 2 grid of 0.05 s.

# %%
import argparse
import json
import os
import pathlib
import time

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


jax.config.update("jax_enable_x64", True)  # deflections are microns
SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
FS = 48_000.0
BAND = (10_000.0, 20_000.0)
DEPTH = 5e-6  # m, nominal
GRID = {"rpm": (1200.0, 1500.0, 1797.0, 2400.0), "load_n": (300.0, 1000.0, 2000.0),
        "width_rad": (0.005, 0.01, 0.02, 0.03)}
QUICK_GRID = {"rpm": (1500.0, 1797.0), "load_n": (500.0, 1500.0), "width_rad": (0.01, 0.03)}


def simulate_grid(grid, duration, key):
    """One batched simulation over the full grid; arrays of shape (n_rpm, n_load, n_width,
    ...)."""
    bearing = jb.get_bearing("cwru-6205-de")

    def member(rpm, load, width):
        model = jb.BearingModel.default(bearing, faults=(jb.OuterRaceFault(width, DEPTH),))
        operating = jb.OperatingConditions.constant(rpm / 60.0, load)
        return model, operating, model.faults[0].effective_depth(bearing)

    @jax.jit
    def run(rpm, load, width):
        # the members as the columns of one ODE (simulate_batch); every member the same
        # slip draw, as before
        model, operating, depth = jax.vmap(member)(rpm, load, width)
        keys = jax.vmap(lambda _: key)(rpm)
        signal = jb.simulate_batch(model, operating, duration=duration, fs=FS, key=keys)
        return signal.acceleration / jb.G, signal.ok, depth

    mesh = np.meshgrid(*(np.asarray(v) for v in grid.values()), indexing="ij")
    shape = mesh[0].shape
    acc, ok, depth = run(*(jnp.asarray(m.ravel()) for m in mesh))
    return (np.asarray(acc).reshape(*shape, -1), np.asarray(ok).reshape(shape),
            np.asarray(depth).reshape(shape), mesh)


def line_amplitude(acc_g, f0):
    f, a = jb.squared_envelope_spectrum(acc_g, FS, BAND)
    f, a = np.asarray(f), np.asarray(a)
    near = np.abs(f - f0) <= max(0.01 * f0, 2 * FS / acc_g.shape[-1])
    return float(a[near].max())


def main(*, out=pathlib.Path("out/sweep"), seed=0, quick=SMOKE_TEST, plot=True):
    grid, duration = (QUICK_GRID, 0.05) if quick else (GRID, 0.5)
    start = time.perf_counter()
    acc, ok, depth, (rpm, load, width) = simulate_grid(grid, duration, jax.random.key(seed))
    seconds = time.perf_counter() - start
    bearing = jb.get_bearing("cwru-6205-de")
    rows = []
    for idx in np.ndindex(ok.shape):
        x = acc[idx]
        f0 = float(bearing.bpfo(rpm[idx] / 60.0))
        row = {"rpm": float(rpm[idx]), "load_n": float(load[idx]),
               "width_rad": float(width[idx]), "effective_depth_m": float(depth[idx]),
               "ok": bool(ok[idx]), "bpfo_hz": f0}
        if ok[idx]:
            centred = x - x.mean()
            row |= {"rms_g": float(np.sqrt(np.mean(x**2))),
                    "kurtosis": float(np.mean(centred**4) / np.mean(centred**2) ** 2),
                    "line_g2": line_amplitude(x, f0)}
        rows.append(row)
    members = ok.size
    result = {"grid": {k: list(v) for k, v in grid.items()}, "duration_s": duration,
              "fs_hz": FS, "depth_m": DEPTH, "members": members,
              "failed": int((~ok).sum()), "seconds_with_compilation": round(seconds, 2),
              "rows": rows}
    write_text(out / "results.json", json.dumps(result, indent=1))
    md = ["# Sweep: speed x load x spall width, one batched call", "",
          f"{members} members ({' x '.join(str(len(v)) for v in grid.values())}), "
          f"{duration} s at {FS / 1e3:.0f} kHz each, one compilation: "
          f"{seconds:.1f} s with the compilation ({members * duration / seconds:.3g} s of "
          "signal per second; BENCHMARKS.md times the step alone). "
          f"Failed members: {result['failed']}.", "",
          "| rpm | load N | width rad | effective depth um | RMS g | kurtosis | "
          "BPFO line g^2 |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        head = (f"| {r['rpm']:.0f} | {r['load_n']:.0f} | {r['width_rad']:.3f} | "
                f"{r['effective_depth_m'] * 1e6:.2f} | ")
        if r["ok"]:
            md.append(head + f"{r['rms_g']:.3f} | {r['kurtosis']:.2f} | {r['line_g2']:.3g} |")
        else:
            md.append(head + "failed | | |")
    write_text(out / "results.md", "\n".join(md) + "\n")
    if plot:
        _figure(out / "sweep.png", rows, grid)
    return result


def _figure(path, rows, grid):
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    loads = grid["load_n"]
    for j, load in enumerate(loads):
        for metric, ax in zip(("line_g2", "rms_g"), axes):
            for i, rpm in enumerate(grid["rpm"]):
                sel = [r for r in rows if r["ok"] and r["rpm"] == rpm and r["load_n"] == load]
                ax.plot([r["width_rad"] for r in sel], [r[metric] for r in sel],
                        marker="o", color=plt.cm.viridis(i / max(len(grid["rpm"]) - 1, 1)),
                        linestyle=("-", "--", ":", "-.")[j % 4],
                        label=f"{rpm:.0f} rpm, {load:.0f} N")
    axes[0].set(xlabel="spall width (rad; narrow spalls are also shallower)",
                ylabel="SES line at BPFO (g$^2$)", yscale="log",
                title="fault line, 10-20 kHz squared envelope")
    axes[1].set(xlabel="spall width (rad)", ylabel="RMS (g)", title="RMS")
    axes[1].legend(fontsize=6, ncol=2)
    fig.suptitle("colour: shaft speed; line style: radial load", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Speed x load x spall width in one batched "
                                             "simulation.")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/sweep"),
                    help="output folder (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0,
                    help="PRNG seed of the slip draws (default: %(default)s)")
    ap.add_argument("--quick", action="store_true",
                    help="a 2 x 2 x 2 grid of 0.05 s instead of 4 x 3 x 4 of 0.5 s (also "
                         "SMOKE_TEST=1)")
    ap.add_argument("--no-plot", action="store_true", help="skip the figure")
    a = ap.parse_args()
    main(out=a.out, seed=a.seed, quick=a.quick or SMOKE_TEST, plot=not a.no_plot)
    print((a.out / "results.md").read_text())
