"""`jaxbearing rul`: remaining useful life from degradation measurements (Paris law, NUTS)."""

import csv
import io
import json
import math
import pathlib
import sys
import warnings

from ._options import count, integer, positive


HELP = "Remaining useful life from crack/damage measurements: Paris law + NumPyro NUTS."
NOISE_PRIOR = (1e-3, 1e-5)  # m: the tutorial's


def add_arguments(p):
    p.add_argument("--csv", type=pathlib.Path, required=True, help="measurements (CSV)")
    p.add_argument("--cycle-column", default="cycles",
                   help="column of load cycles, counted from the crack's start: the law "
                        "grows the crack from a0 at cycle 0, and the RUL counts from the "
                        "last row or --now (default: cycles)")
    p.add_argument("--value-column", default="crack_m",
                   help="column of crack size in m (default: crack_m; the Paris law's C "
                        "and the priors are in m)")
    p.add_argument("--threshold", type=positive, required=True,
                   help="failure crack size (m)")
    p.add_argument("--dsigma", type=positive, default=75.0,
                   help="stress range in MPa, as C is calibrated (default 75)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--a0", type=positive, default=None,
                       help="fix the initial crack at this size (m; default: inferred)")
    group.add_argument("--infer-a0", action="store_true",
                       help="infer a0 (the default; kept for scripts that pass it)")
    p.add_argument("--a0-prior", type=positive, default=0.01,
                   help="median of the lognormal prior of an inferred a0 (m; log-sd 0.25, "
                        "the tutorial's; default 0.01)")
    p.add_argument("--noise-prior", type=positive, nargs=2, metavar=("MEAN", "SD"),
                   default=NOISE_PRIOR,
                   help="truncated-Normal prior of the measurement noise (m; default "
                        "1e-3 1e-5, the tutorial's)")
    p.add_argument("--samples", type=count(10), default=1000,
                   help="draws per chain (default 1000)")
    p.add_argument("--warmup", type=count(1), default=None,
                   help="warm-up draws (default: samples)")
    p.add_argument("--chains", type=count(1), default=4, help="chains (default 4)")
    p.add_argument("--seed", type=integer, default=0, help="PRNG seed (default 0)")
    p.add_argument("--noisy-path", action="store_true",
                   help="failure at the first crossing of a noisy predicted path on a "
                        "1-cycle grid (the tutorial's way; default: the latent, noise-free "
                        "crack crossing the threshold, exact and grid-free)")
    p.add_argument("--no-noise", action="store_true",
                   help="the latent crossing (the default; kept for scripts that pass it)")
    p.add_argument("--now", type=float, default=None, metavar="CYCLE",
                   help="count the RUL from this cycle, at or after the last measurement "
                        "(default: the last measurement's cycle); after it, the unit is "
                        "taken as still running then: posterior paths that reach the "
                        "threshold before --now are dropped (their share is in the JSON)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=pathlib.Path, default=None,
                   help="also write the JSON object to this .json file (missing folders "
                        "are created)")
    p.add_argument("--progress", action="store_true",
                   help="show the sampler's progress bar even when stderr is not a terminal "
                        "(default: shown on a terminal)")


def read_columns(path: pathlib.Path, x_col: str, y_col: str):
    from ..data._recording import read_text

    text = read_text(path)
    if not text.endswith("\n"):
        warnings.warn(f"{path.name}: the last line has no line end: a truncated file? Its last "
                      "row is used as it stands", stacklevel=2)
    with io.StringIO(text, newline="") as fh:
        reader = csv.DictReader(fh)
        fields = [f.strip() for f in reader.fieldnames or []]  # "cycles, crack_m" too
        reader.fieldnames = fields
        for col in (x_col, y_col):
            if col not in fields:
                hint = ""
                if len(fields) == 1 and any(c in fields[0] for c in ";\t "):
                    hint = "; one column read: the columns must be separated by commas"
                elif x_col in fields or y_col in fields:
                    hint = "; --cycle-column and --value-column name the columns"
                raise ValueError(f"{path.name}: no column {col!r} (columns: "
                                 f"{', '.join(fields)}){hint}")
        xs, ys = [], []
        for i, row in enumerate(reader, start=2):
            if None in row or None in row.values():
                raise ValueError(f"{path.name}, line {i}: not the {len(fields)} fields of the "
                                 f"header ({', '.join(fields)})")
            try:
                xs.append(float(row[x_col]))
                ys.append(float(row[y_col]))
            except (TypeError, ValueError):
                raise ValueError(f"{path.name}, line {i}: not a number") from None
            if not (math.isfinite(xs[-1]) and math.isfinite(ys[-1])):
                raise ValueError(f"{path.name}, line {i}: NaN or inf")
    return xs, ys


def run(args) -> int:
    import jax
    import numpy as np

    import jaxbearing as jb

    from ..prognosis._rul import MAX_GRID

    cycles, crack = jb.validate_measurements(
        *read_columns(args.csv, args.cycle_column, args.value_column), growing=True)
    if crack[-1] >= args.threshold:
        raise ValueError(f"the last measurement {crack[-1]:g} already reaches the threshold "
                         f"{args.threshold:g}")
    if args.out is not None:  # before the sampling: a path that cannot be written fails now
        from .._outputs import prepare_output

        prepare_output(args.out, suffixes=(".json",), what="--out")
    now = float(cycles[-1]) if args.now is None else args.now
    if not math.isfinite(now):
        raise ValueError(f"--now must be a finite cycle, got {now:g}")
    if now < cycles[-1]:
        raise ValueError(f"--now {now:g} is before the last measurement (cycle {cycles[-1]:g}): "
                         "the RUL counts from a cycle at or after it")
    running = bool(now > cycles[-1])  # known to run at --now: paths failed before it dropped
    a0 = args.a0  # None: inferred
    if a0 is None and args.a0_prior >= crack.max():
        raise ValueError(f"--a0-prior {args.a0_prior:g} is at or above every measurement "
                         f"(largest {crack.max():g}): give the median of the initial crack "
                         "in the data's units")
    if a0 is not None and a0 >= args.threshold:
        raise ValueError(f"--a0 {a0:g} is at or above --threshold {args.threshold:g}")
    if a0 is not None and a0 > crack.max():
        raise ValueError(f"--a0 {a0:g} is above every measurement (largest {crack.max():g}): "
                         "the crack would have shrunk")
    noise = tuple(float(v) for v in args.noise_prior)
    if a0 is not None and a0 > crack[0] + 3.0 * noise[0]:
        # The law's crack grows from a0 at cycle 0, so the first measurement lies at or
        # above a0 but for its noise.
        warnings.warn(f"--a0 {a0:g} is {(a0 - crack[0]) / noise[0]:.1f} noise means "
                      f"({noise[0]:g}) above the first measurement {crack[0]:g} (cycle "
                      f"{cycles[0]:g}): the crack grows from a0 at cycle 0, so the first "
                      "measurements would sit below every path; check --a0 or "
                      "--noise-prior", stacklevel=1)
    if crack.max() > 1.0:
        warnings.warn(f"crack sizes up to {crack.max():g}: above 1 m, are they in mm? The "
                      "Paris law's C (prior ln C ~ N(-23, 1.1)), the noise prior and a0 are "
                      "in m: give the sizes in m, or the RUL is wrong (overconfident with "
                      "the default noise prior)", stacklevel=1)
    k_mcmc, k_rul = jax.random.split(jax.random.key(args.seed))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        post = jb.run_nuts(cycles, crack, args.dsigma, key=k_mcmc, a0=a0,
                           num_samples=args.samples, num_warmup=args.warmup or args.samples,
                           num_chains=args.chains,
                           progress=args.progress or sys.stderr.isatty(),
                           priors=jb.ParisPriors(a0=(float(np.log(args.a0_prior)), 0.25),
                                                 noise=noise))
    rul = jb.rul_samples(post.samples, now, args.threshold, args.dsigma, key=k_rul,
                         noise=args.noisy_path)
    failed = float(np.mean(rul <= 0))  # paths past the threshold at `now`
    if running:
        if failed == 1.0:
            raise ValueError(f"every posterior path reaches --threshold {args.threshold:g} "
                             f"before --now {now:g}: by this model the unit cannot still run "
                             f"then (last measurement at cycle {cycles[-1]:g})")
        rul = rul[rul > 0]
    finite = rul[np.isfinite(rul)]
    if finite.size == 0:
        raise ValueError(f"no posterior path reaches --threshold {args.threshold:g} within "
                         f"{MAX_GRID} cycles of cycle {now:g}: the threshold lies far beyond "
                         f"the measured growth (last measurement {crack[-1]:g}), or the data "
                         "show almost none")
    out = {
        "rul_percentiles": jb.percentiles(finite),
        # Said, not implied: the percentiles are of the draws that fail within the grid.
        "rul_percentiles_conditional_on_failure": True,
        # --now after the last row: the unit runs at --now, paths failed before it dropped
        "rul_conditional_on_running_at_now": running,
        "rul_mean": float(np.mean(finite)),
        "current_cycle": now,
        "threshold": args.threshold, "dsigma": args.dsigma,
        "a0": "inferred" if a0 is None else a0,
        "posterior": post.summary,
        "diagnostics": {
            "divergences": post.divergences,
            "max_r_hat": max(v["r_hat"] for v in post.summary.values()),
            "min_n_eff": min(v["n_eff"] for v in post.summary.values()),
            "warnings": post.warnings, "chains": args.chains, "samples_per_chain": args.samples,
            "never_failing_fraction": float(np.mean(~np.isfinite(rul))),
            # paths past the threshold at current_cycle: RUL 0 when it is the last row,
            # dropped when --now lies after it
            "already_failed_fraction": failed,
            "wall_s": post.seconds_with_compile,
        },
        "noise_in_prediction": bool(args.noisy_path),
    }
    if args.out is not None:
        from .._outputs import write_text

        write_text(args.out, json.dumps(out, indent=2) + "\n")
    if args.json:
        print(json.dumps(out))
    else:
        p = out["rul_percentiles"]
        print(f"RUL at cycle {now:g}: median {p['50']:.0f} cycles (90 % interval "
              f"{p['5']:.0f}-{p['95']:.0f}); r_hat max {out['diagnostics']['max_r_hat']:.3f}, "
              f"{post.divergences} divergences")
    notes = list(post.warnings)
    if running and failed > 0.05:
        notes.append(f"{failed:.0%} of the posterior's paths reach --threshold "
                     f"{args.threshold:g} between the last measurement (cycle "
                     f"{cycles[-1]:g}) and --now {now:g}; they are dropped: the RUL is "
                     "conditional on the unit running at --now")
    elif not running and failed > 0.5:
        notes.append(f"{failed:.0%} of the posterior's paths have already crossed "
                     f"--threshold {args.threshold:g} at cycle {now:g} (RUL 0): the "
                     f"threshold lies within the measurements' noise of the last one "
                     f"({crack[-1]:g})")
    for note in notes:  # on stderr, as every warning of the tools
        print(f"jaxbearing rul: warning: {note}", file=sys.stderr)
    return 0
