"""`jaxbearing simulate`: one simulated record to an `.npz` (and a figure)."""

import argparse
import dataclasses
import json
import pathlib
import sys

import numpy as np

from ._options import integer, nonnegative, positive


HELP = "Simulate the accelerometer signal of a (faulty) bearing and save it as .npz."

DEFAULT_WIDTH = {"outer": 0.03, "inner": 0.03, "ball": 0.1}
CWRU_EDM_DEPTH = 0.011 * 0.0254  # m; capped by the ball's geometry in the model


def add_arguments(p):
    from ..dynamics._presets import BEARINGS

    p.add_argument("--bearing", default="cwru-6205-de", choices=sorted(BEARINGS),
                   help="geometry preset (default: cwru-6205-de)")
    p.add_argument("--fault", default=None, choices=["none", "outer", "inner", "ball"],
                   help="spall location (default: the fault of --params if it has one, "
                        "else none)")
    p.add_argument("--rpm", type=positive, required=True,
                   help="shaft speed in rpm (plausible: 60-60000)")
    p.add_argument("--duration", type=positive, default=1.0, help="seconds (default: 1.0)")
    p.add_argument("--fs", type=positive, default=48_000.0,
                   help="sampling rate in Hz (default: 48000; at least twice the resonance)")
    p.add_argument("--load", type=nonnegative, default=1000.0,
                   help="radial load in N (default: 1000; plausible: 1 N - 100 kN)")
    p.add_argument("--depth", type=nonnegative, default=None,
                   help="spall depth in m (default: that of --params' fault, else 2.794e-4, "
                        "CWRU's EDM depth; the ball cannot drop deeper than the spall's "
                        "width allows)")
    p.add_argument("--width", type=positive, default=None,
                   help="spall width in rad: angle at the bearing centre for race spalls "
                        "(default 0.03), at the ball centre for a ball spall (default 0.1); "
                        "--params' fault, if any, gives the default")
    p.add_argument("--sharpness", type=positive, default=None,
                   help="switch smoothing sharpness (default: that of --params, else 1; "
                        "spall edges of 0.5 um / sharpness)")
    p.add_argument("--params", type=pathlib.Path, default=None,
                   help="JSON object overriding model parameters by symbol (ms, mp, mr, "
                        "ks, kp, kr, kb, cs, cp, cr, c, slip), SI units; or the output of "
                        "`jaxbearing identify`, whose parameters, fault and smoothing are "
                        "replayed")
    p.add_argument("--noise", type=nonnegative, default=None,
                   help="sensor noise standard deviation in m/s^2 (default: the noise_std "
                        "`identify` wrote into --params, scaled by sqrt(--fs / its fs) so the "
                        "noise's spectral density stays; else 0; plausible: 0-100)")
    p.add_argument("--dt-max", type=positive, default=None,
                   help="largest integration step in s (default: 1e-6); with --rtol, the "
                        "grid the adaptive solution is read on (default then: 8e-6)")
    p.add_argument("--rtol", type=positive, default=None,
                   help="adaptive steps (diffrax PID controller, atol = 1e-6 rtol) to this "
                        "relative tolerance, below 0.1, instead of the fixed grid, e.g. 1e-6: "
                        "5-10x less integration time at 0.003 %% RMS error (the main job: "
                        "26 s against 55 s in all; BENCHMARKS.md, work-precision; "
                        "compilation, tens of seconds, is the same); default: the fixed grid")
    p.add_argument("--dtype", default="float64", choices=["float64", "float32"],
                   help="precision of the integration (default float64). float32: RMS "
                        "1e-6 to 2e-5 off float64's on records of 0.1 s and more, up to "
                        "2.4e-3 on short ones with 0-1 impacts (BENCHMARKS.md), on the "
                        "fixed grid only (not with --rtol); 1.5-1.6x the throughput in "
                        "batches (simulate_batch), no faster for one record (batch 1)")
    p.add_argument("--seed", type=integer, default=0,
                   help="PRNG seed for slip and noise (default: 0)")
    p.add_argument("--out", type=pathlib.Path, required=True, help="output .npz file")
    p.add_argument("--plot", type=pathlib.Path, default=None,
                   help="also draw waveform and envelope spectrum to this .png")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="the integration's progress bar on stderr (default: shown when "
                        "stderr is a terminal; none with --dtype float32)")


def _read_params(path) -> tuple[dict, dict, dict, float | None]:
    """(parameters, fault, smoothing, noise) from a `--params` file; the fault and
    smoothing may be empty, the noise None, a number, or (noise_std, the fs it was
    identified at)."""
    if path is None:
        return {}, {}, {}, None
    path = pathlib.Path(path)
    if not path.is_file():
        raise ValueError(f"--params {path}: no such file")
    try:
        values = json.loads(path.read_text())
    except UnicodeDecodeError:
        raise ValueError(f"--params {path}: not a text (JSON) file") from None
    except json.JSONDecodeError as err:
        raise ValueError(f"--params {path}: not valid JSON ({err.msg}, line {err.lineno})")
    if not isinstance(values, dict):
        raise ValueError(f"--params {path}: expected a JSON object of symbol -> value")
    if "parameters" not in values or not isinstance(values["parameters"], dict):
        return values, {}, {}, None
    # `jaxbearing identify` output: replay its parameters, fault and smoothing.
    fault = values.get("fault") or {}
    smoothing = values.get("smoothing") or {}
    for name, part in (("fault", fault), ("smoothing", smoothing)):
        if not isinstance(part, dict):
            raise ValueError(f"--params {path}: '{name}' must be a JSON object")
    noise = values.get("noise_std")
    if noise is not None and (isinstance(noise, bool) or not isinstance(noise, int | float)
                              or not noise >= 0):
        raise ValueError(f"--params {path}: 'noise_std' must be a number >= 0, got {noise!r}")
    fs = values.get("fs")
    if noise is not None and isinstance(fs, int | float) and not isinstance(fs, bool) \
            and fs > 0:
        noise = (noise, float(fs))  # white noise at that rate
    return values["parameters"], fault, smoothing, noise


def build_model(args):
    """The model of the command line, completed by `--params`; returns
    `(model, fault kind, width, depth, noise_std)` as simulated."""
    import jaxbearing as jb

    geometry = jb.get_bearing(args.bearing)
    values, fault_in, smoothing_in, noise_in = _read_params(args.params)
    params = jb.ModelParameters.from_dict(values, base=jb.ModelParameters.for_bearing(geometry))
    # `identify` names the fault as diagnosis does ("outer_race"); accept both spellings.
    identified = {"outer_race": "outer", "inner_race": "inner"}.get(
        fault_in.get("kind"), fault_in.get("kind"))
    if identified == "normal":
        identified = None  # no fault
    if identified not in (None, "outer", "inner", "ball"):
        raise ValueError(f"--params {args.params}: fault kind {fault_in.get('kind')!r} is not "
                         "one of outer_race, inner_race, ball, normal")
    kind = args.fault or identified or "none"
    if kind == "none":
        given = [f"--{k}" for k in ("depth", "width") if getattr(args, k) is not None]
        if given:
            raise ValueError(f"{' and '.join(given)} without a fault: add --fault outer, "
                             "inner or ball")
    # The identified fault's sizes and position are the defaults; options override them.
    sizes = {"width": DEFAULT_WIDTH.get(kind, 0.03), "depth": CWRU_EDM_DEPTH}
    if kind == identified:
        sizes |= {k: fault_in[k] for k in ("width", "depth", "position") if k in fault_in}
    sizes |= {k: getattr(args, k) for k in ("width", "depth") if getattr(args, k) is not None}
    classes = {"outer": jb.OuterRaceFault, "inner": jb.InnerRaceFault, "ball": jb.BallFault}
    fault = (classes[kind](**sizes),) if kind in classes else ()
    sharpness = args.sharpness if args.sharpness is not None else smoothing_in.get(
        "sharpness", 1.0)
    hard = bool(smoothing_in.get("hard", False)) and args.sharpness is None
    smoothing = jb.Smoothing(hard=True) if hard else jb.Smoothing(float(sharpness))
    if args.noise is not None:
        noise = args.noise
    elif isinstance(noise_in, tuple):  # the same spectral density at this --fs
        noise = noise_in[0] * (args.fs / noise_in[1]) ** 0.5
    else:
        noise = noise_in or 0.0
    return (jb.BearingModel(geometry, params, fault, smoothing), kind, sizes["width"],
            sizes["depth"], float(noise))


def run(args) -> int:
    import jax

    import jaxbearing as jb

    from .._outputs import atomic_path, prepare_output

    prepare_output(args.out, suffixes=(".npz",), what="--out")
    if args.plot is not None:
        prepare_output(args.plot, suffixes=(".png", ".pdf", ".svg"), what="--plot")
    model, kind, width, depth, noise = build_model(args)
    operating = jb.OperatingConditions.from_rpm(args.rpm, args.load)
    if args.rtol is not None and args.dtype == "float32":
        raise ValueError("--dtype float32 runs on the fixed grid only: drop --rtol (e.g. "
                         "--dt-max 8e-6 --dtype float32: 0.16 % in RMS, BENCHMARKS.md)")
    if args.rtol is not None:
        import diffrax

        if not args.rtol < 0.1:
            raise ValueError(f"--rtol must be below 0.1 (e.g. 1e-6), got {args.rtol:g}")
        if args.dt_max is None:
            args.dt_max = 8e-6
        config = jb.SimulationConfig(
            dt_max=args.dt_max, dtype=args.dtype, stepsize_controller=diffrax.PIDController(
                rtol=args.rtol, atol=1e-6 * args.rtol))
    else:
        if args.dt_max is None:
            args.dt_max = 1e-6
        config = jb.SimulationConfig(dt_max=args.dt_max, dtype=args.dtype)
    if args.progress and args.dtype == "float32":
        print("no progress bar in float32 (it integrates in pieces, each its own solve)",
              file=sys.stderr, flush=True)
    elif args.dtype != "float32" and (args.progress if args.progress is not None
                                      else sys.stderr.isatty()):
        import diffrax

        from ..dynamics._simulate import substeps

        steps = round(args.duration * args.fs) * substeps(args.fs, args.dt_max)
        # about 200 updates whatever the length (each one is a host callback)
        config = dataclasses.replace(config, progress_meter=diffrax.TqdmProgressMeter(
            refresh_steps=max(20, steps // 200)))
        print("compiling the simulation (tens of seconds the first time), then integrating",
              file=sys.stderr, flush=True)
    try:
        signal = jb.simulate(model, operating, duration=args.duration, fs=args.fs,
                             key=jax.random.key(args.seed), noise_std=noise, config=config)
    except ValueError as err:  # the library names its fields; say the options
        raise ValueError(str(err).replace("SimulationConfig.dt_max", "--dt-max")
                         .replace("dtype='float32'", "--dtype float32")
                         .replace("dtype='float64'", "--dtype float64")
                         .replace("noise_std", "--noise")) from None
    if not bool(signal.ok):
        raise ValueError(f"simulation failed: {jb.RESULTS[signal.result]}".replace(
            "Try increasing `max_steps`.", "Loosen --rtol or use the fixed grid."))
    accel = np.asarray(signal.acceleration, dtype=np.float64)
    params = model.params.to_dict()
    with atomic_path(args.out) as tmp, tmp.open("wb") as fh:
        _save(fh, args, accel, signal, kind, depth, width, model, params, noise)
    if args.plot is not None:
        from ..plot._figures import default_band, plot_waveform_and_envelope

        band = default_band(args.fs, model.linear_modes_hz()["pedestal_resonator_y"][1])
        title = (f"simulated {args.bearing}, fault: {kind}, {args.rpm:g} rpm, "
                 f"{args.load:g} N")
        plot_waveform_and_envelope(signal.t, accel / jb.G, args.fs, model.geometry,
                                   args.rpm / 60.0, band=band, fault=kind,
                                   title=title, path=args.plot)
    rms_g = float(np.sqrt(np.mean(accel**2)) / jb.G)
    print(f"wrote {args.out} ({accel.size} samples at {args.fs:g} Hz, RMS {rms_g:.3f} g; "
          f"stored in m/s^2)" + ("" if args.plot is None else f" and {args.plot}"))
    return 0


def _save(fh, args, accel, signal, kind, depth, width, model, params, noise):
    np.savez(
        fh,
        acceleration=accel,
        fs=np.float64(args.fs),
        t=np.asarray(signal.t, dtype=np.float64),
        bearing=np.str_(args.bearing),
        fault=np.str_(kind),
        rpm=np.float64(args.rpm),
        load=np.float64(args.load),
        depth=np.float64(depth if kind != "none" else 0.0),
        width=np.float64(width if kind != "none" else 0.0),
        sharpness=np.float64(model.smoothing.sharpness),
        hard_switches=np.bool_(model.smoothing.hard),
        seed=np.int64(args.seed),
        noise_std=np.float64(noise),
        dt=np.float64(signal.dt),
        rtol=np.float64(args.rtol if args.rtol is not None else np.nan),
        dtype=np.str_(args.dtype),
        parameters=np.str_(json.dumps(params)),
        units=np.str_("acceleration: m/s^2; fs: Hz; t: s; load: N; depth: m; width: rad; "
                      "noise_std: m/s^2; dt: s (the fixed step, or with rtol the grid the "
                      "adaptive solution was read on); rtol: NaN on the fixed grid"),
    )
