"""`jaxbearing identify`: fit model parameters to a recording (swarm, then gradients)."""

import json
import math
import pathlib

import numpy as np

from ._options import count, integer, positive


HELP = ("Identify model parameters from a recording: a particle swarm, then "
        "Levenberg-Marquardt on the same objective, then the standard errors.")
EPILOG = """\
The fault kind comes from `diagnose` on the record; its envelope band (kurtogram) is the
band of the envelope-line feature. Free parameters and search ranges (SI):
  kr  resonator stiffness  1e8-1e10 N/m, cut where the resonance passes 0.45 fs
  cr  resonator damping    5e2-1e4 N s/m
  kb  Hertz contact        3e9-3e10 N/m^1.5
  c   radial clearance     1e-7-1e-5 m
  depth  spall depth       2e-7-2e-5 m (when a fault is found)
  noise  sensor noise      1e-2-30 m/s^2 (white, beside the model)
Fixed: the geometry (--bearing), the masses and shaft/pedestal springs, the radial load
(--load), the spall width (--width), switch smoothing sharpness 0.05.

The defaults take about 4.5 minutes on 2 CPU cores (268 s in benchmarks/identify_record.py).
The JSON: `parameters` (all 12, SI; replay with `simulate --params`), `identified` (the
free ones), `loss_swarm`/`loss_refined` (the one objective at the swarm's best and after
refinement), `feature_loss_*` (the thesis's feature loss there, reported only),
`simulations`, `uncertainty` (standard errors in the search coordinates: decades for
log10 ones; `interval_95` in SI; `sloppy` combinations; `at_bound`), `noise_std` (m/s^2),
`units`."""


def add_arguments(p):
    from ..data._examples import EXAMPLES
    from ..dynamics._presets import BEARINGS

    p.add_argument("file", type=pathlib.Path, nargs="?", default=None,
                   help="a measured record (.mat, .csv) or a `jaxbearing simulate` .npz "
                        "(or --example)")
    p.add_argument("--example", choices=sorted(EXAMPLES), default=None,
                   help="identify on a real CWRU excerpt shipped with the package instead "
                        "of a file (2 s at 12 kHz; normal: 1 s at 48 kHz)")
    p.add_argument("--bearing", default=None, choices=sorted(BEARINGS),
                   help="geometry (default: the file's, else cwru-6205-de)")
    p.add_argument("--channel", default=None, help="channel (as for diagnose)")
    p.add_argument("--rpm", type=positive, default=None,
                   help="shaft speed in rpm (default: the file's)")
    p.add_argument("--fs", type=positive, default=None,
                   help="sampling rate in Hz (default: the file's)")
    p.add_argument("--load", type=positive, default=1000.0,
                   help="radial load in N, fixed (default 1000; CWRU's records do not say)")
    p.add_argument("--particles", type=count(2), default=25, help="swarm size (default 25)")
    p.add_argument("--iterations", type=count(0), default=20,
                   help="swarm iterations (default 20)")
    p.add_argument("--refine-steps", type=count(0), default=10,
                   help="Levenberg-Marquardt steps after the swarm, on the same objective "
                        "(default 10; 0: none)")
    p.add_argument("--duration", type=positive, default=0.2,
                   help="simulated seconds per evaluation (default 0.2)")
    p.add_argument("--width", type=positive, default=0.02,
                   help="spall width in rad, fixed (default 0.02)")
    p.add_argument("--seed", type=integer, default=0, help="PRNG seed (default 0)")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true",
                     help="show progress bars even when stderr (where they are drawn) is "
                          "not a terminal (default: shown on a terminal)")
    bar.add_argument("--quiet", action="store_true",
                     help="no progress bars and no summary, only errors and warnings")
    p.add_argument("--no-uncertainty", action="store_true",
                   help="skip the identifiability analysis (Gauss-Newton information, "
                        "standard errors, sloppy combinations)")
    p.add_argument("--out", type=pathlib.Path, required=True, help="output params.json")


FAULT_CLASS = {"outer_race": "OuterRaceFault", "inner_race": "InnerRaceFault",
               "ball": "BallFault"}
TARGET = {"outer_race": "bpfo", "inner_race": "bpfi", "ball": "2bsf", "normal": "bpfo"}


def run(args) -> int:
    import sys

    import jax

    import jaxbearing as jb

    from .._outputs import prepare_output, write_text

    prepare_output(args.out, suffixes=(".json",), what="--out")
    if (args.file is None) == (args.example is None):
        raise ValueError("give a recording file or --example NAME (one of the two)")
    if args.example is not None:
        args.file = jb.example_path(args.example)
    rec = jb.load_recording(args.file, args.channel, args.fs)
    fs = args.fs or rec.fs
    rpm = args.rpm or rec.rpm
    if rpm is None:
        raise ValueError(f"{args.file.name}: shaft speed unknown: pass --rpm")
    geometry = jb.get_bearing(args.bearing or rec.bearing or "cwru-6205-de")
    measured = rec.signal / jb.G if rec.unit == "m/s^2" else rec.signal
    if measured.size < 1024:
        raise ValueError(f"{args.file.name}: {measured.size} samples; identify needs a record "
                         "of at least 1024 (its spectra average 16 Welch segments of at "
                         "least 64 samples)")
    if fs is None:
        raise ValueError(f"{args.file.name}: sampling rate unknown: pass --fs")
    if round(args.duration * fs) < 1024:
        need = math.ceil(1024 / fs * 1e4) / 1e4
        raise ValueError(f"--duration {args.duration:g} s is {args.duration * fs:.1f} samples "
                         f"at {fs:g} Hz; each simulation needs at least 1024 for its spectrum "
                         f"(--duration >= {need:g} s)")
    diagnosis = jb.diagnose(measured, fs, rpm / 60.0, geometry)
    fault = diagnosis.fault
    faults = ()
    if fault != "normal":
        faults = (getattr(jb, FAULT_CLASS[fault])(width=args.width, depth=5e-6),)
    ff = {k: float(v) for k, v in geometry.fault_frequencies(rpm / 60.0).items()}
    ff["2bsf"] = 2 * ff["bsf"]
    template = jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry), faults,
                               jb.Smoothing(0.05))
    names = [n for n in jb.identification._identify.DEFAULT_FREE if faults or n != "depth"]
    operating = jb.OperatingConditions.from_rpm(rpm, args.load)
    problem = jb.make_problem(template, operating, measured, fs, band=diagnosis.band_hz,
                              target_hz=ff[TARGET[fault]], names=names, duration=args.duration,
                              key=jax.random.key(args.seed + 1))
    progress = args.progress or (not args.quiet and sys.stderr.isatty())
    result = jb.identify(problem, key=jax.random.key(args.seed), n_particles=args.particles,
                         n_iterations=args.iterations, refine_steps=args.refine_steps,
                         progress=progress, with_uncertainty=not args.no_uncertainty)
    x = np.array([result.parameters[n] for n in problem.names])
    model = problem.model_at(x)
    unc = result.uncertainty
    out = {
        "parameters": model.params.to_dict(),
        "loss_swarm": result.loss_swarm,
        "loss_refined": result.loss_refined,
        "simulations": result.simulations,
        "feature_loss_swarm": result.feature_loss_swarm,
        "feature_loss_refined": result.feature_loss_refined,
        "identified": result.parameters,
        "fault": ({"kind": fault, "depth": float(model.faults[0].depth), "width": args.width,
                   "position": float(model.faults[0].position)}
                  if faults else {"kind": "normal"}),
        # What `simulate --params` needs to replay exactly this model.
        "smoothing": {"sharpness": float(template.smoothing.sharpness),
                      "hard": template.smoothing.hard},
        # The sensor noise identified beside the model (m/s^2): `simulate --noise`.
        "noise_std": float(result.parameters.get("noise", 0.0)),
        "resonance_hz": float(model.linear_modes_hz()["pedestal_resonator_y"][1]),
        "damping_ratio": float(jb.identification.damping_ratio(model.params)),
        "uncertainty": None if unc is None else unc.to_dict(),
        "diagnosis": {"fault": fault, "band_hz": list(diagnosis.band_hz)},
        "rpm": rpm, "fs": fs, "load_n": args.load, "bearing": geometry.name,
        "swarm": {"particles": args.particles, "iterations": args.iterations,
                  "history_best": result.history_best.tolist()},
        "refine_steps": result.refine_steps, "seed": args.seed,
        "units": {"parameters": "SI (kg, N/m, N/m^1.5, N s/m, m)", "noise_std": "m/s^2",
                  "identified.noise": "m/s^2", "fault.depth": "m", "fault.width": "rad",
                  "resonance_hz": "Hz", "rpm": "rev/min", "fs": "Hz", "load_n": "N",
                  "uncertainty.standard_error": "decades (log10 coordinates), else SI",
                  "uncertainty.interval_95": "SI", "measured record": "g"},
    }
    write_text(args.out, json.dumps(out, indent=2))
    if not args.quiet:
        if args.refine_steps == 0:
            how = "no refinement asked"
        elif result.refine_steps == 0:
            how = "no refinement step lowered it"
        else:
            how = f"{result.loss_refined:.4g} after {result.refine_steps} accepted steps"
        print(f"wrote {args.out}: loss {result.loss_swarm:.4g} (swarm); {how}; "
              f"{result.simulations} simulations")
        if unc is None:
            print("identified: " + ", ".join(f"{n} = {v:.4g}"
                                             for n, v in result.parameters.items()))
        if unc is not None:
            print("identified (standard errors from the Gauss-Newton information):")
            print(unc.summary())
    return 0
