"""Benchmark: the two-stage RUL posterior of many units, `run_two_stage_batch` (one
compiled program for all) against `run_two_stage` per unit (a program each), in the same
run: seconds per unit, compilation included, and the agreement of their RUL medians.

    python benchmarks/two_stage_batch.py --json benchmarks/results/two_stage_batch.json
"""

import argparse
import json
import pathlib
import sys
import time
import warnings


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import pin_cores, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--units", type=int, default=16)
    ap.add_argument("--draws", type=int, default=300, help="draws and warm-up per chain")
    ap.add_argument("--chunks", type=int, nargs="+", default=[1, 4, 16])
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--target-accept", type=float, default=0.99,
                    help="NUTS target acceptance (default: the library's, %(default)s; "
                         "BENCHMARKS.md's table was measured at 0.9, the default then)")
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    import jaxbearing as jb

    # The histories of experiments/rul_coverage.py: a known prior, now independent of
    # the unit, one indicator value every 100 s.
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "experiments"))
    import rul_coverage

    prior = rul_coverage.truth_prior()
    keys = iter(jax.random.split(jax.random.key(0), 8 * args.units))
    units = []
    while len(units) < args.units:
        h = rul_coverage.history(next(keys), prior, "independent")
        if h is not None:
            units.append(h)
    run = {"num_samples": args.draws, "num_warmup": args.draws, "num_chains": 4,
           "smoothing": 50.0, "target_accept": args.target_accept}

    t0 = time.perf_counter()
    single = []
    for i, h in enumerate(units):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            single.append(jb.run_two_stage(h["t"], h["h"], prior=prior,
                                           key=jax.random.key(100 + i), now=h["now"],
                                           **run))
        jax.clear_caches()  # as rul_coverage did: each length compiles anew
    single_s = time.perf_counter() - t0
    rows = {"run_two_stage, per unit": {"seconds": single_s,
                                        "seconds_per_unit": single_s / args.units}}
    medians = {}
    for chunk in args.chunks:
        t0 = time.perf_counter()
        posts = jb.run_two_stage_batch([h["t"] for h in units], [h["h"] for h in units],
                                       prior=prior, key=jax.random.key(1),
                                       nows=[h["now"] for h in units], chunk=chunk, **run)
        s = time.perf_counter() - t0
        rows[f"run_two_stage_batch, chunk {chunk}"] = {"seconds": s,
                                                       "seconds_per_unit": s / args.units}
        medians[chunk] = [float(np.median(p.rul)) for p in posts]
    ref = np.array([np.median(p.rul) for p in single])
    agreement = {f"chunk {c}": float(np.median(np.abs(np.array(m) / ref - 1)))
                 for c, m in medians.items()}
    base = rows["run_two_stage, per unit"]["seconds"]
    summary = {
        "units": args.units, "draws": args.draws, "warmup": args.draws, "chains": 4,
        "target_accept": args.target_accept,
        "rows": rows,
        "ratios": {k: base / v["seconds"] for k, v in rows.items() if "batch" in k},
        "median_relative_difference_of_rul_medians": agreement,
        "cores": args.cores, "jax": jax.__version__, "backend": jax.default_backend(),
    }
    print(json.dumps(summary, indent=2))
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
