"""`jaxbearing reproduce`: every experiment of the study, one report and one JSON."""

import pathlib
import sys

from ._options import count, positive
from ._reproduce import EXPERIMENTS


HELP = ("Reproduce the study: run every experiment (or --only some) into OUT, write "
        "OUT/report.md and OUT/results.json.")
EPILOG = """\
Each experiment runs as its own process, its output in OUT/<name>/ and its console in
OUT/<name>/log.txt; one that fails is reported and the others go on; one whose data are
missing is skipped. A rerun skips what an earlier run finished unless --force.
Exit code 0 when none failed and one ran at least, 1 otherwise.

experiments, in order:
""" + "\n".join(f"  {e.name:<17} {e.title}" for e in EXPERIMENTS)


def add_arguments(p):
    p.add_argument("--out", type=pathlib.Path, required=True,
                   help="output folder (created; report.md and results.json go there)")
    p.add_argument("--quick", action="store_true",
                   help="every experiment at smoke size (about 25 minutes on 2 cores; "
                        "default: the full study, about 3 hours)")
    p.add_argument("--force", action="store_true",
                   help="rerun experiments an earlier run finished (default: skip them)")
    p.add_argument("--data", type=pathlib.Path, default=None,
                   help="data folder (default: $JAXBEARING_DATA, else ../shared/data beside "
                        "the checkout); experiments whose data are missing are skipped")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="run only these experiments (default: all)")
    p.add_argument("--jobs", type=count(1), default=1,
                   help="experiments run at a time, each its own process (default 1: each "
                        "experiment already keeps 2 cores busy, and two at a time on 2 cores "
                        "took 1.7-2x as long each)")
    p.add_argument("--timeout", type=positive, default=None,
                   help="stop an experiment after this many seconds (default: no limit)")


def run(args) -> int:
    from ._reproduce import reproduce

    outcomes = reproduce(args.out, quick=args.quick, force=args.force, data=args.data,
                         only=args.only, timeout=args.timeout,
                         jobs=args.jobs, progress=sys.stderr.isatty())
    for o in outcomes:
        print(f"{o.name:<17} {o.status:<8} {o.seconds:7.0f} s  {o.reason}")
    print(f"report: {args.out / 'report.md'}")
    if not any(o.status in ("ok", "cached") for o in outcomes):
        print("jaxbearing reproduce: error: no experiment ran (is --data right?)",
              file=sys.stderr)
        return 1
    return 1 if any(o.status == "failed" for o in outcomes) else 0
