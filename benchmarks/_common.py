"""What every benchmark script does the same way: pin to cores, write the JSON."""

import json
import os
import pathlib


def pin_cores(cores: int) -> None:
    """Restrict this process to the first `cores` cores (0: leave as is), before JAX starts,
    so that ratios against single-threaded peers are per core."""
    if cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, set(range(cores)))


def write_json(path: pathlib.Path | None, summary: dict) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2))
    print(f"wrote {path}")


def every_parameter(batch: int, fr: float) -> dict:
    """A batch in which every member differs in every parameter (speed, load, stiffnesses,
    clearance, slip, spall width and depth), as in a swarm or a sweep: NumPy arrays."""
    import numpy as np

    u = np.linspace(0.0, 1.0, batch)
    return dict(fr=fr * (0.95 + 0.1 * u), load=800.0 + 400.0 * u, kr=4.5e9 + 1e9 * u,
                kb=9e9 + 1e9 * u, c=(0.7 + 0.3 * u) * 1e-6, slip=0.01 + 0.01 * u,
                width=0.04 + 0.02 * u, depth=(4.0 + 2.0 * u) * 1e-6)


def member(p: dict, model):
    """One member of `every_parameter` (indexed, or under `jax.vmap`): its model (the
    outer-race spall of `model` resized) and operating conditions."""
    import dataclasses

    import jaxbearing as jb

    params = dataclasses.replace(model.params, kr=p["kr"], kb=p["kb"], c=p["c"],
                                 slip=p["slip"])
    return (jb.BearingModel(model.geometry, params,
                            (jb.OuterRaceFault(p["width"], p["depth"]),)),
            jb.OperatingConditions.constant(p["fr"], p["load"]))


def add_replot_option(parser) -> None:
    """`--replot JSON`: draw `--figure` from an earlier run's results instead of running."""
    parser.add_argument("--replot", type=pathlib.Path, default=None,
                        help="only draw --figure from this JSON of an earlier run")


def replotted(args, plot) -> bool:
    """Draw `args.figure` from `args.replot` with `plot(summary, path)` if asked; whether
    it was (the script then stops)."""
    if args.replot is None:
        return False
    if args.figure is None:
        raise SystemExit("--replot needs --figure")
    plot(json.loads(args.replot.read_text()), args.figure)
    return True
