"""Benchmark: how the cost of a batched simulation grows with the batch size, the signal's
length and the number of balls.

`simulate_batch`, every parameter batched (`_common.every_parameter`), CWRU 6205 with an
outer-race spall at 48 kHz output, the default `SimulationConfig` unless `--dt-max` says
otherwise; throughput in particle-steps per second of the fixed grid
(members x duration x fs x q, q the substeps per output sample), compilation excluded,
one core unless `--cores`. Three sweeps: batch 1-4096 at a short length, length at batch
64, and balls 7-15 (the 6205's geometry with `n_balls` changed) at batch 64.

    python benchmarks/scaling.py --json benchmarks/results/scaling.json \
        --figure docs/scaling.png
"""

import argparse
import dataclasses
import os
import pathlib
import platform
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import add_replot_option, every_parameter, member, pin_cores, replotted, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--figure", type=pathlib.Path, default=None)
    ap.add_argument("--batches", type=int, nargs="+",
                    default=[1, 4, 16, 64, 256, 1024, 4096])
    ap.add_argument("--batch-duration", type=float, default=0.002)
    ap.add_argument("--durations", type=float, nargs="+", default=[0.002, 0.01, 0.05, 0.2])
    ap.add_argument("--balls", type=int, nargs="+", default=[7, 9, 12, 15])
    ap.add_argument("--dt-max", type=float, default=None)
    ap.add_argument("--cores", type=int, default=1)
    add_replot_option(ap)
    args = ap.parse_args(argv)
    if replotted(args, plot):
        return
    pin_cores(args.cores)

    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    import jaxbearing as jb
    from jaxbearing.dynamics._simulate import substeps

    fs, fr = 48_000.0, 1797.0 / 60
    config = jb.SimulationConfig() if args.dt_max is None else jb.SimulationConfig(
        dt_max=args.dt_max)
    q = substeps(fs, config.dt_max)
    base = jb.get_bearing("cwru-6205-de")

    def measure(batch, duration, n_balls=base.n_balls):
        geometry = dataclasses.replace(base, n_balls=n_balls)
        model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
        sweep = {k: jax.numpy.asarray(v) for k, v in every_parameter(batch, fr).items()}
        mod, ope = jax.vmap(lambda p: member(p, model))(sweep)
        keys = jax.random.split(jax.random.key(0), batch)

        def fn(mod, ope, k):
            return jb.simulate_batch(mod, ope, duration=duration, fs=fs, key=k,
                                     config=config)

        t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(mod, ope, keys).compile()
        compile_s = time.perf_counter() - t0
        walls = []
        for _ in range(2 if batch * duration < 1.0 else 1):
            t0 = time.perf_counter()
            sig = compiled(mod, ope, keys)
            sig.acceleration.block_until_ready()
            walls.append(time.perf_counter() - t0)
        steps = round(duration * fs) * q
        row = {"batch": batch, "duration_s": duration, "n_balls": n_balls,
               "steps_per_member": steps, "wall_s": min(walls), "compile_s": compile_s,
               "particle_steps_per_s": batch * steps / min(walls),
               "all_ok": bool(np.all(np.asarray(sig.ok)))}
        print(f"batch {batch:5d}  {duration:6g} s  {n_balls:2d} balls: "
              f"{row['particle_steps_per_s']:.3e} particle-steps/s  (run {min(walls):.2f} s, "
              f"compile {compile_s:.1f} s)", flush=True)
        return row

    rows = {"batch": [measure(b, args.batch_duration) for b in args.batches],
            "duration": [measure(64, d) for d in args.durations],
            "balls": [measure(64, 0.01, n) for n in args.balls]}
    summary = {
        "rows": rows, "q": q, "dt": 1.0 / (fs * q), "fs": fs,
        "config": repr(config),
        "model": "cwru-6205-de (n_balls varied in the balls sweep), outer-race spall, "
                 "every parameter batched, simulate_batch",
        "cores": args.cores,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "cpu_count": os.cpu_count(), "jax": jax.__version__,
                    "device": str(jax.devices()[0])},
    }
    write_json(args.json, summary)
    if args.figure is not None:
        plot(summary, args.figure)


def plot(summary, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    for ax, (key, field, label) in zip(axes, (
            ("batch", "batch", "batch size"),
            ("duration", "duration_s", "simulated duration (s), batch 64"),
            ("balls", "n_balls", "number of balls, batch 64, 0.01 s")), strict=True):
        rows = summary["rows"][key]
        rates = [r["particle_steps_per_s"] for r in rows]
        ax.plot([r[field] for r in rows], rates, "o-")
        ax.set_ylim(min(rates) / 2, max(rates) * 2)  # a factor of 2 of room either side
        ax.set_xscale("log" if key != "balls" else "linear")
        ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("particle-steps / s")
        ax.grid(True, which="both", alpha=0.3)
    m = summary["machine"]
    fig.suptitle(f"simulate_batch throughput, {summary['cores']} core(s) of a "
                 f"{m['cpu_count']}-core {m['processor'] or 'x86-64'} ({m['device']}, "
                 f"jax {m['jax']}), step {summary['dt'] * 1e6:.2f} us", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
