"""`jaxbearing diagnose`: name the fault of a recording by envelope analysis."""

import json
import pathlib

from ._options import positive


HELP = ("Diagnose a recording (CWRU/Paderborn .mat, a simulated .npz; FEMTO .csv snapshots "
        "load but are 0.1 s long, and diagnose needs at least 0.4 s).")


def add_arguments(p):
    from ..data._examples import EXAMPLES
    from ..dynamics._presets import BEARINGS

    p.add_argument("file", type=pathlib.Path, nargs="?", default=None,
                   help="the recording (or --example)")
    p.add_argument("--example", choices=sorted(EXAMPLES), default=None,
                   help="diagnose a real CWRU excerpt shipped with the package instead of a "
                        "file (2 s at 12 kHz; normal: 1 s at 48 kHz)")
    p.add_argument("--channel", default=None,
                   help="channel: DE, FE or BA for CWRU (default DE); horizontal or "
                        "vertical for FEMTO; a channel name for Paderborn")
    p.add_argument("--rpm", type=positive, default=None,
                   help="shaft speed in rpm (overrides the file's; required if it has none)")
    p.add_argument("--fs", type=positive, default=None,
                   help="sampling rate in Hz (required when the file does not say; an "
                        "error when it contradicts the file)")
    p.add_argument("--bearing", default=None, choices=sorted(BEARINGS),
                   help="geometry (default: what the file says, else cwru-6205-de)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=pathlib.Path, default=None,
                   help="draw the squared envelope spectrum with the families marked")


def run(args) -> int:
    import jaxbearing as jb

    from .._outputs import prepare_output

    if (args.file is None) == (args.example is None):
        raise ValueError("give a recording file or --example NAME (one of the two)")
    if args.example is not None:
        args.file = jb.example_path(args.example)
    if args.plot is not None:
        prepare_output(args.plot, suffixes=(".png", ".pdf", ".svg"), what="--plot")
    rec = jb.load_recording(args.file, args.channel, args.fs)
    fs = args.fs or rec.fs
    rpm = args.rpm or rec.rpm
    if rpm is None:
        raise ValueError(f"{args.file.name}: shaft speed unknown (the file has none): "
                         "pass --rpm")
    if fs is None:
        raise ValueError(f"{args.file.name}: sampling rate unknown: pass --fs")
    bearing = args.bearing or rec.bearing or "cwru-6205-de"
    geometry = jb.get_bearing(bearing)
    result = jb.diagnose(rec.signal, fs, rpm / 60.0, geometry)
    if args.plot is not None:
        from ..plot._figures import plot_diagnosis

        plot_diagnosis(rec.signal, fs, geometry, result,
                       title=f"{args.file.name} ({rec.channel}), {rpm:g} rpm",
                       path=args.plot)
    if args.json:
        out = result.to_json() | {"file": str(args.file), "channel": rec.channel,
                                  "rpm": rpm, "bearing": bearing, "label": rec.label}
        print(json.dumps(out, default=lambda v: None if v is None else float(v)))
    else:
        ff = result.fault_frequency_hz
        line = (f"{ff:.2f} Hz vs theory {result.theoretical_frequency_hz:.2f} Hz "
                f"(accuracy {result.accuracy_percent:.2f} %)" if ff else "no fault line")
        print(f"{args.file.name}: {result.fault}: {line}; band "
              f"{result.band_hz[0]:.0f}-{result.band_hz[1]:.0f} Hz")
        print("scores (dB): " + ", ".join(f"{k} {v:.1f}" for k, v in result.scores.items()))
    return 0
