"""Benchmark: wall time of the diagnosis pipeline, jaxbearing against NumPy/SciPy.

One 10 s CWRU record (`diagnose`, compiled once, then timed), and a batch of all 24
12 kHz drive-end records cropped to one length (`diagnose_batch`, one compiled call),
against the same pipeline in NumPy/SciPy (`diagnose_reference.py`, one record after
another) in the same run. One core, as for the simulation benchmark.

    python benchmarks/diagnose.py --json benchmarks/results/diagnose.json
"""

import argparse
import os
import pathlib
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import pin_cores, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")))
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    import diagnose_reference as dref

    import jaxbearing as jb

    paths = sorted((args.data / "cwru" / "12k_drive_end").glob("*.mat"))
    recs = [jb.load_cwru(p) for p in paths]
    n = min(r.signal.size for r in recs)
    signals = np.stack([r.signal[:n] for r in recs])
    speeds = np.array([r.shaft_hz for r in recs])
    g = jb.get_bearing("cwru-6205-de")
    orders = {k: np.asarray(v).tolist() for k, v in jb.family_orders(g).items()}
    results = []

    def timed(fn):
        best = np.inf
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        return best

    # one record
    t0 = time.perf_counter()
    jb.diagnose(signals[0], 12_000.0, speeds[0], g)
    first = time.perf_counter() - t0
    one = timed(lambda: jb.diagnose(signals[0], 12_000.0, speeds[0], g))
    results.append({"impl": "jax", "task": "one record", "records": 1, "wall_s": one,
                    "compile_s": first - one})
    ref_one = timed(lambda: dref.diagnose(signals[0], 12_000.0, speeds[0], orders))
    results.append({"impl": "numpy", "task": "one record", "records": 1, "wall_s": ref_one,
                    "compile_s": 0.0})
    # batch
    t0 = time.perf_counter()
    jb.diagnose_batch(signals, 12_000.0, speeds, g)
    first = time.perf_counter() - t0
    batch = timed(lambda: jb.diagnose_batch(signals, 12_000.0, speeds, g))
    results.append({"impl": "jax", "task": "batch", "records": len(recs), "wall_s": batch,
                    "compile_s": first - batch})
    ref_batch = timed(lambda: [dref.diagnose(x, 12_000.0, s, orders)
                               for x, s in zip(signals, speeds)])
    results.append({"impl": "numpy", "task": "batch", "records": len(recs),
                    "wall_s": ref_batch, "compile_s": 0.0})
    for r in results:
        print(f"{r['impl']:6s} {r['task']:10s} ({r['records']:2d} records): "
              f"{r['wall_s'] * 1e3:8.1f} ms  compile {r['compile_s']:.2f} s")
    summary = {"results": results, "samples_per_record": int(n), "fs": 12_000.0,
               "cores": args.cores, "jax": jax.__version__,
               "ratios": {"numpy/jax one record": ref_one / one,
                          "numpy/jax batch": ref_batch / batch}}
    for k, v in summary["ratios"].items():
        print(f"{k}: {v:.2f}x")
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
