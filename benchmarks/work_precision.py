"""Benchmark: accuracy per unit of work of the integration schemes `simulate` offers.

A batch of 64 members, every parameter batched (`_common.every_parameter`: speed, load,
stiffnesses, clearance, slip, spall width and depth, each member its own PRNG key), CWRU
6205 with an outer-race spall, 48 kHz output, integrated by `simulate_batch` (and, for the
adaptive controller, `vmap(simulate)`, where each member takes its own steps). For each
scheme: the wall time of the batch (compilation excluded, one core) and, per member, the
error against a converged reference (fixed-step Tsit5 at 0.25 us) of

- the RMS of the record (relative),
- its kurtosis (relative),
- the amplitude of the squared-envelope-spectrum line at the member's BPFO (dB),

reported as the worst member. Schemes: Tsit5 on the fixed grid at several steps
(`SimulationConfig.dt_max`), Tsit5 with diffrax's PID controller at several tolerances,
and Bosh3 (3rd order) and Dopri8 (8th order) on the fixed grid.

Then the issue-15 goal, measured directly: one second of 48 kHz output at batch 64 with the
default scheme (or `--second-dt-max` / `--second-rtol`), its wall time, and its accuracy
over that second on `--check` members spread over the batch against Tsit5 at 1 us.

    python benchmarks/work_precision.py --json benchmarks/results/work_precision.json \
        --figure docs/work_precision.png --second 0
    python benchmarks/work_precision.py --json benchmarks/results/work_precision.json \
        --no-sweep --second-dt-max 8e-6
    python benchmarks/work_precision.py --json benchmarks/results/work_precision.json \
        --no-sweep --second-rtol 1e-5
"""

import argparse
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
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--duration", type=float, default=0.1, help="simulated s per scheme")
    ap.add_argument("--second", type=float, default=1.0,
                    help="duration of the goal run (0: skip it)")
    ap.add_argument("--check", type=int, default=8,
                    help="members of the goal run checked against the reference, spread "
                         "over the batch")
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--second-dt-max", type=float, default=None,
                    help="the goal run's fixed step (default: SimulationConfig()'s)")
    ap.add_argument("--second-dtype", default="float64",
                    help="the goal run's dtype (float32: its error against float64's 1 us)")
    ap.add_argument("--second-rtol", type=float, default=None,
                    help="the goal run with the PID controller at this rtol instead")
    ap.add_argument("--no-sweep", action="store_true",
                    help="only the goal run, added to --json's goal_runs if it exists")
    ap.add_argument("--quick", action="store_true", help="a few schemes only (a smoke run)")
    add_replot_option(ap)
    args = ap.parse_args(argv)
    if replotted(args, plot):
        return
    pin_cores(args.cores)

    import jax

    jax.config.update("jax_enable_x64", True)
    import diffrax
    import numpy as np

    import jaxbearing as jb

    fs, fr = 48_000.0, 1797.0 / 60
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    sweep = every_parameter(args.batch, fr)
    bpfo = np.asarray(sweep["fr"]) * geometry.bpfo_order
    keys = jax.random.split(jax.random.key(0), args.batch)
    members = jax.vmap(lambda p: member(p, model))(
        {k: jax.numpy.asarray(v) for k, v in sweep.items()})

    def run(config, duration, how="batch", members_at=None):
        """Records of the batch under `config`, the wall time of one run (compiled
        ahead), the compilation time and whether every member succeeded."""
        (mod, ope), k = members, keys
        if members_at is not None:
            (mod, ope), k = jax.tree_util.tree_map(lambda x: x[members_at], (members, keys))

        if how == "batch":
            def fn(mod, ope, k):
                return jb.simulate_batch(mod, ope, duration=duration, fs=fs, key=k,
                                         config=config)
        else:
            def fn(mod, ope, k):
                return jax.vmap(lambda a, b, c: jb.simulate(
                    a, b, duration=duration, fs=fs, key=c, config=config))(mod, ope, k)

        t0 = time.perf_counter()
        compiled = jax.jit(fn).lower(mod, ope, k).compile()
        compile_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        sig = compiled(mod, ope, k)
        sig.acceleration.block_until_ready()
        wall = time.perf_counter() - t0
        ok = np.asarray(sig.ok)
        return np.asarray(sig.acceleration), wall, compile_s, bool(ok.all())

    def features(acc, lines):
        """Per member: RMS, kurtosis and the SES line amplitude at `lines` (Hz)."""
        acc = np.asarray(acc)
        centred = acc - acc.mean(axis=-1, keepdims=True)
        rms = np.sqrt(np.mean(acc**2, axis=-1))
        kurt = np.mean(centred**4, axis=-1) / np.var(acc, axis=-1) ** 2
        f, ses = jb.squared_envelope_spectrum(acc, fs, band=(1000.0, 0.45 * fs))
        ses, df = np.asarray(ses), f[1] - f[0]
        amp = np.array([float(jb.amplitude_at(f, ses[i], lines[i], 1.5 * df))
                        for i in range(acc.shape[0])])
        return rms, kurt, amp

    def waveform(acc, ref):
        """The worst member's RMS difference of the records, relative to its RMS."""
        return float(np.max(np.sqrt(np.mean((acc - ref) ** 2, axis=-1))
                            / np.sqrt(np.mean(ref ** 2, axis=-1))))

    def errors(acc, ref_feat, lines):
        rms, kurt, amp = features(acc, lines)
        r0, k0, a0 = ref_feat
        return {"rms_rel": float(np.max(np.abs(rms / r0 - 1))),
                "kurtosis_rel": float(np.max(np.abs(kurt / k0 - 1))),
                "line_db": float(np.max(np.abs(20 * np.log10(amp / a0))))}

    fixed = {"Tsit5": jb.SimulationConfig().solver, "Bosh3": diffrax.Bosh3(),
             "Dopri8": diffrax.Dopri8()}
    schemes = []  # (label, family, config, how)
    for dt_max in (1e-6, 2e-6, 4e-6, 6e-6, 8e-6):
        schemes.append((f"Tsit5 fixed dt_max={dt_max:g}", "Tsit5 fixed",
                        jb.SimulationConfig(dt_max=dt_max), "batch"))
    for dt_max in (1e-6, 2e-6, 4e-6, 8e-6):
        schemes.append((f"Tsit5 fixed float32 dt_max={dt_max:g}", "Tsit5 fixed float32",
                        jb.SimulationConfig(dt_max=dt_max, dtype="float32"), "batch"))
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7):
        pid = diffrax.PIDController(rtol=rtol, atol=1e-6 * rtol)
        cfg = jb.SimulationConfig(dt_max=8e-6, stepsize_controller=pid, max_steps=8.0)
        schemes.append((f"Tsit5 PID rtol={rtol:g} (simulate_batch)", "Tsit5 PID batch", cfg,
                        "batch"))
        schemes.append((f"Tsit5 PID rtol={rtol:g} (vmap)", "Tsit5 PID vmap", cfg, "vmap"))
    for dt_max in (0.5e-6, 1e-6, 2e-6):
        schemes.append((f"Bosh3 fixed dt_max={dt_max:g}", "Bosh3 fixed",
                        jb.SimulationConfig(dt_max=dt_max, solver=fixed["Bosh3"]), "batch"))
    for dt_max in (4e-6, 8e-6):
        schemes.append((f"Dopri8 fixed dt_max={dt_max:g}", "Dopri8 fixed",
                        jb.SimulationConfig(dt_max=dt_max, solver=fixed["Dopri8"]), "batch"))
    if args.quick:
        schemes = [s for s in schemes if "1e-06" in s[0] or "4e-06" in s[0]
                   or "rtol=1e-05" in s[0]][:4]

    rows, ref_wall, ref_ok = [], None, None
    if args.no_sweep:
        schemes = []
    else:
        print(f"reference: Tsit5 fixed, dt_max 0.25 us, batch {args.batch}, "
              f"{args.duration} s", flush=True)
        ref, ref_wall, _, ref_ok = run(jb.SimulationConfig(dt_max=0.25e-6), args.duration)
        ref_feat = features(ref, bpfo)
    for label, family, config, how in schemes:
        acc, wall, compile_s, ok = run(config, args.duration, how)
        row = {"scheme": label, "family": family, "wall_s": wall, "compile_s": compile_s,
               "all_ok": ok, "waveform_rel": waveform(acc, ref), **errors(acc, ref_feat, bpfo)}
        rows.append(row)
        print(f"{label:44s} {wall:7.2f} s  RMS {100 * row['rms_rel']:.4f} %  kurtosis "
              f"{100 * row['kurtosis_rel']:.3f} %  line {row['line_db']:.4f} dB  ok {ok}",
              flush=True)

    summary = {
        "rows": rows, "reference_wall_s": ref_wall, "reference_ok": ref_ok,
        "batch": args.batch, "duration_s": args.duration, "fs": fs,
        "model": "cwru-6205-de, outer-race spall, every parameter batched "
                 "(_common.every_parameter), 48 kHz output",
        "reference": "Tsit5 fixed step, dt_max 0.25 us (q = 84)",
        "errors": "worst member of the batch",
        "cores": args.cores,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "cpu_count": os.cpu_count(), "jax": jax.__version__,
                    "diffrax": diffrax.__version__},
    }

    if args.second > 0:
        if args.second_rtol is not None:
            pid = diffrax.PIDController(rtol=args.second_rtol, atol=1e-6 * args.second_rtol)
            chosen = jb.SimulationConfig(dt_max=args.second_dt_max or 8e-6,
                                         stepsize_controller=pid, max_steps=8.0)
            name, how = f"Tsit5 PID rtol={args.second_rtol:g} (vmap)", "vmap"
        elif args.second_dt_max is not None:
            chosen = jb.SimulationConfig(dt_max=args.second_dt_max, dtype=args.second_dtype)
            name = f"Tsit5 fixed dt_max={args.second_dt_max:g}"
        else:
            chosen = jb.SimulationConfig(dtype=args.second_dtype)
            name = "default SimulationConfig()"
        if args.second_dtype != "float64":
            name += f" {args.second_dtype}"
        if args.second_rtol is None:
            how = "batch"
            name += " (simulate_batch)"
        acc, wall, compile_s, ok = run(chosen, args.second, how)
        # members spread over the sweep's range (low to high speed, load, stiffness)
        at = np.unique(np.round(np.linspace(0, args.batch - 1, min(args.check, args.batch)))
                       .astype(int))
        tight, _, _, _ = run(jb.SimulationConfig(dt_max=1e-6), args.second, members_at=at)
        goal = {"scheme": name, "duration_s": args.second,
                "batch": args.batch, "wall_s": wall, "compile_s": compile_s, "all_ok": ok,
                "checked_members": at.tolist(), "reference": "Tsit5 fixed, dt_max 1 us",
                "waveform_rel": waveform(acc[at], tight),
                **errors(acc[at], features(tight, bpfo[at]), bpfo[at])}
        print(f"goal run: {args.second} s at batch {args.batch}: {wall:.1f} s; RMS "
              f"{100 * goal['rms_rel']:.4f} %, line {goal['line_db']:.4f} dB "
              f"(members {at.tolist()} against dt_max 1 us)", flush=True)
        if args.no_sweep and args.json is not None and args.json.exists():
            import json  # add this goal run to an earlier run's results

            summary = json.loads(args.json.read_text())
        summary.setdefault("goal_runs", []).append(goal)

    write_json(args.json, summary)
    if args.figure is not None and rows:
        plot(summary, args.figure)


def plot(summary, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), constrained_layout=True)
    families = sorted({r["family"] for r in summary["rows"]})
    metrics = (("rms_rel", "RMS error (relative)", 5e-3),
               ("kurtosis_rel", "kurtosis error (relative)", None),
               ("line_db", "BPFO line error (dB)", 0.1))
    for ax, (key, title, goal) in zip(axes, metrics, strict=True):
        for fam in families:
            rows = [r for r in summary["rows"] if r["family"] == fam]  # step or tolerance order
            ax.loglog([r["wall_s"] for r in rows], [max(r[key], 1e-9) for r in rows], "o-",
                      label=fam)
        if goal is not None:
            ax.axhline(goal, color="k", lw=0.8, ls="--", label="issue-15 tolerance")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # no crowded labels
        ax.set_xlabel(f"wall time (s), batch {summary['batch']} x {summary['duration_s']} s")
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    m = summary["machine"]
    fig.suptitle(f"work-precision, worst of {summary['batch']} members, one core of "
                 f"{m['cpu_count']}-core {m['processor'] or 'x86-64'} (jax {m['jax']})",
                 fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
