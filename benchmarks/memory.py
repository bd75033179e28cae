"""Benchmark: peak memory of the gradient of a simulation with respect to every parameter,
against the signal's length and the batch size.

The loss is the mean square of the simulated record (48 kHz output, CWRU 6205 with an
outer-race spall, the default `SimulationConfig`, in float64 or, for the cases that say
so, `dtype="float32"`: fixed-step Tsit5 and diffrax's
`RecursiveCheckpointAdjoint`, whose binomial checkpointing keeps about sqrt(2 n) states of
an n-step solve and recomputes the rest); its gradient is taken with respect to every
array of the model (stiffnesses, damping, masses, clearance, slip, the spall's size and
place). Batches of more than one member go through `simulate_batch` (the loss summed over
the members). Each case runs in a fresh process, whose peak resident memory
(`ru_maxrss`) is reported beside that of the same process after only the forward
simulation, and of one that only imports JAX and builds the model; and XLA's own count
of the compiled program's working memory (`memory_analysis().temp_size_in_bytes`), which
compilation does not inflate.

    python benchmarks/memory.py --json benchmarks/results/memory.json
"""

import argparse
import json
import os
import pathlib
import platform
import resource
import subprocess
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import pin_cores, write_json  # noqa: E402


CASES = [(0.01, 1, "float64"), (0.1, 1, "float64"), (1.0, 1, "float64"), (0.01, 8, "float64"),
         (0.01, 64, "float64"), (0.1, 64, "float64"), (0.01, 1, "float32"), (1.0, 1, "float32"),
         (0.01, 64, "float32")]


def child(mode: str, duration: float, batch: int, dtype: str) -> None:
    """One measurement in this process: `mode` is "import", "forward" or "gradient";
    `dtype` the integration's (`SimulationConfig(dtype=...)`)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import equinox as eqx
    import jax.numpy as jnp

    import jaxbearing as jb

    fs, fr = 48_000.0, 1797.0 / 60
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    operating = jb.OperatingConditions.constant(fr, 1000.0)
    key = jax.random.key(0)
    # every number of the model an array, so that the gradient covers it (simulate_batch
    # shares 0-d arrays between the members; their gradient sums over them)
    model = jax.tree_util.tree_map(
        lambda x: jnp.asarray(x, dtype=float) if isinstance(x, float) else x, model)
    if batch > 1:
        key = jax.random.split(key, batch)
    config = jb.SimulationConfig(dtype=dtype)

    def loss(m):
        if batch > 1:
            sig = jb.simulate_batch(m, operating, duration=duration, fs=fs, key=key,
                                    config=config)
        else:
            sig = jb.simulate(m, operating, duration=duration, fs=fs, key=key,
                              config=config)
        return jnp.sum(jnp.mean(sig.acceleration**2, axis=-1))

    out = {}
    if mode in ("forward", "gradient"):
        fn = loss if mode == "forward" else eqx.filter_value_and_grad(loss)
        arrays, static = eqx.partition(model, eqx.is_array)
        t0 = time.perf_counter()
        compiled = jax.jit(lambda a: fn(eqx.combine(a, static))).lower(arrays).compile()
        out["compile_s"] = time.perf_counter() - t0
        stats = compiled.memory_analysis()  # XLA's buffer assignment: the program's own
        out["temp_mb"] = stats.temp_size_in_bytes / 2**20  # working memory
        out["output_mb"] = stats.output_size_in_bytes / 2**20
        t0 = time.perf_counter()
        result = compiled(arrays)
        jax.block_until_ready(result)
        out["seconds"] = time.perf_counter() - t0
        if mode == "gradient":
            value, grad = result
            leaves = [x for x in jax.tree_util.tree_leaves(grad) if eqx.is_inexact_array(x)]
            out["gradient_leaves"] = len(leaves)
            out["gradient_finite"] = all(bool(jnp.all(jnp.isfinite(x))) for x in leaves)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print("RESULT " + json.dumps(out), flush=True)


def measure(mode, duration, batch, dtype, cores):
    cmd = [sys.executable, __file__, "--child", mode, str(duration), str(batch), dtype,
           "--cores", str(cores)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError(f"{mode} {duration} {batch} {dtype} failed:\n{proc.stderr[-2000:]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--child", nargs=4, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cases", nargs="+", default=None,
                    help="duration:batch[:dtype], e.g. 0.01:1 1.0:1:float32 (default: the "
                         "table's; dtype float64 unless given)")
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    if args.child is not None:
        mode, duration, batch, dtype = args.child
        child(mode, float(duration), int(batch), dtype)
        return

    def case(text):
        duration, batch, *dtype = text.split(":")
        dtype = dtype[0] if dtype else "float64"
        if dtype not in ("float64", "float32"):
            ap.error(f"--cases {text}: the dtype must be float64 or float32")
        return float(duration), int(batch), dtype

    cases = CASES if args.cases is None else [case(c) for c in args.cases]
    base = measure("import", 0.01, 1, "float64", args.cores)
    print(f"import and model only: {base['peak_rss_mb']:.0f} MB", flush=True)
    rows = []
    for duration, batch, dtype in cases:
        fwd = measure("forward", duration, batch, dtype, args.cores)
        grad = measure("gradient", duration, batch, dtype, args.cores)
        steps = round(duration * 48_000) * 21
        rows.append({"duration_s": duration, "batch": batch, "dtype": dtype, "steps": steps,
                     "forward_peak_mb": fwd["peak_rss_mb"],
                     "gradient_peak_mb": grad["peak_rss_mb"],
                     "forward_temp_mb": fwd["temp_mb"], "gradient_temp_mb": grad["temp_mb"],
                     "forward_s": fwd["seconds"], "gradient_s": grad["seconds"],
                     "forward_compile_s": fwd["compile_s"],
                     "gradient_compile_s": grad["compile_s"],
                     "gradient_finite": grad["gradient_finite"],
                     "gradient_leaves": grad["gradient_leaves"],
                     # what storing every step's 10 states of every member would take
                     "all_states_mb": steps * batch * 10 * (4 if dtype == "float32" else 8)
                     / 2**20})
        r = rows[-1]
        print(f"{duration:5g} s x {batch:3d} {dtype}: forward {r['forward_temp_mb']:8.1f} MB "
              f"working, {r['forward_peak_mb']:5.0f} MB peak ({r['forward_s']:.1f} s); "
              f"gradient {r['gradient_temp_mb']:8.1f} MB working, "
              f"{r['gradient_peak_mb']:5.0f} MB peak ({r['gradient_s']:.1f} s); every "
              f"state stored: {r['all_states_mb']:.0f} MB; finite {r['gradient_finite']}",
              flush=True)
    import jax

    write_json(args.json, {
        "rows": rows, "import_peak_mb": base["peak_rss_mb"],
        "loss": "sum over members of the mean square of the record; gradient with respect "
                "to every inexact array of the model",
        "adjoint": "diffrax.RecursiveCheckpointAdjoint() (binomial checkpointing)",
        "step": "fixed Tsit5, dt = 1/(48 kHz x 21) = 0.99 us",
        "cores": args.cores,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "cpu_count": os.cpu_count(), "jax": jax.__version__},
    })


if __name__ == "__main__":
    main()
