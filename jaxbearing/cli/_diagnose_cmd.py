"""`jaxbearing diagnose`: name the fault of a recording by envelope analysis."""

import json
import pathlib
import sys

from ._options import positive


HELP = ("Diagnose a recording (CWRU/Paderborn/Ottawa .mat, a simulated .npz; FEMTO .csv "
        "snapshots load but are 0.1 s long, and diagnose needs at least 0.4 s): a p-value "
        "per fault family against the squared envelope spectrum's noise floor, the shaft "
        "speed refined within +-3 %, and order tracking under variable speed.")
EPILOG = """\
decision: each family (outer race BPFO, inner race BPFI with +-fr sidebands, ball 2xBSF
with +-FTF sidebands; 3 harmonics each) is tested at alpha/3, so that a healthy record is
called faulty with probability alpha (default 0.01). "normal" when none is significant.
The JSON's p_values are per family; scores are -10 log10 p in dB ("normal" scores the
threshold -10 log10(alpha/3)).

variable speed: an Ottawa-layout file (Channel_1 accelerometer, Channel_2 encoder at 1024
pulses per revolution) or an .npz with a tacho entry is order-tracked from it; any other
record is order-tracked from --speed-profile, a CSV with a header and columns t_s,rpm
(seconds from the record's first sample, shaft speed in rpm, linearly interpolated; it
must cover the record).

records: at least 0.4 s (8 / floor half-width of 20 Hz); a 0.1 s FEMTO snapshot is too
short. Speeds whose lines fall above fs/2 are refused. Files: CWRU, Paderborn, Ottawa .mat;
FEMTO acc_*.csv; a .csv of one column of samples (a header line allowed; --fs); an .npz
with the signal as 'acceleration' (or as its only array) and optional fs, rpm, bearing,
label, unit, channel entries, and tacho (a tacho or encoder channel of the same length,
with pulses_per_rev, default 1: the record is then order-tracked from it);
`jaxbearing simulate --out` writes one.

--json keys: fault (outer_race, inner_race, ball, normal); fault_frequency_hz (the named
family's first line as found) and theoretical_frequency_hz (at the stated speed), null for
normal; speed_scale (the fitted factor; 1.0 for normal: nothing fitted) and
line_deviation_percent; p_values, scores, alpha, significant (families below alpha/3: a
strong fault makes others significant too, so not a list of faults); method and band_hz
(the envelope band); spectral_kurtosis; evidence (per family: statistic, p-value and its
parts, fitted factor, each line's dB over the floor, null for a line left out because it
sits on a shaft harmonic); accuracy_percent (the thesis's measure: >= 97 % by
construction, for comparison only); shaft_hz and fs as analysed; file, channel, rpm,
rpm_source (option, file, signal), rpm_estimate (the shaft-harmonic estimate, null when
unclear), bearing, domain (time or order); label is the file's own label (from its name
or entries), not a result. p-values below ~1e-10 are extrapolated and only rank.
"""


def add_arguments(p):
    from ..data._examples import EXAMPLES
    from ..dynamics._presets import BEARINGS

    p.add_argument("file", type=pathlib.Path, nargs="?", default=None,
                   help="the recording (or --example)")
    p.add_argument("--example", choices=sorted(EXAMPLES), default=None,
                   help="diagnose a real CWRU excerpt shipped with the package instead of a "
                        "file (2 s at 12 kHz; normal: 1 s at 48 kHz)")
    p.add_argument("--channel", default=None,
                   help="channel: DE, FE or BA for CWRU (default: the faulty bearing's, FE "
                        "for a Fan_End file, else DE; the geometry stays the faulty "
                        "bearing's whatever the channel); horizontal or "
                        "vertical for FEMTO; a channel name for Paderborn")
    p.add_argument("--rpm", type=positive, default=None,
                   help="shaft speed in rpm (default: the file's; a CWRU-named file with "
                        "none is diagnosed at the speed its shaft harmonics show near the "
                        "nominal speed of its load; any other file without one at the "
                        "speed its shaft harmonics show within --rpm-range, found without "
                        "a guess, which can lock on a multiple of the speed: pass --rpm "
                        "when it is known)")
    p.add_argument("--rpm-range", type=positive, nargs=2, default=None, metavar=("LO", "HI"),
                   help="where to look for the shaft speed of a file that states none "
                        "and has no nominal one (default 300-6000 rpm, narrowed to what "
                        "the record resolves; records of at least 8 s; ignored when the "
                        "speed is known)")
    p.add_argument("--fs", type=positive, default=None,
                   help="sampling rate in Hz (required when the file does not say; an "
                        "error when it contradicts the file)")
    p.add_argument("--bearing", default=None, choices=sorted(BEARINGS),
                   help="geometry (default: what the file says, else cwru-6205-de)")
    p.add_argument("--speed-profile", type=pathlib.Path, default=None, metavar="CSV",
                   help="variable speed: a CSV with columns t_s,rpm; the families are "
                        "then tested in the order domain (default: constant speed, or "
                        "the encoder of an Ottawa file)")
    p.add_argument("--alpha", type=positive, default=0.01,
                   help="false-alarm rate per record (default 0.01)")
    p.add_argument("--methods", default="kurtogram",
                   help="comma-separated: kurtogram (default: the kurtogram's band), "
                        "full_band, med (minimum entropy deconvolution), band_search (every "
                        "band of the tree, Bonferroni over the bands), ies (the cyclic "
                        "coherence averaged over carriers); several: the smallest p-value "
                        "times their number. The JSON's method says which found the line")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", type=pathlib.Path, default=None,
                   help="draw the squared envelope spectrum with the families marked")


def _methods(text: str) -> tuple:
    from ..diagnosis._diagnose import METHODS

    methods = tuple(m.strip() for m in text.split(",") if m.strip())
    if not methods or any(m not in METHODS for m in methods):
        raise ValueError(f"--methods must be a comma-separated list of {', '.join(METHODS)}; "
                         f"got {text!r}")
    return methods


def run(args) -> int:
    import jaxbearing as jb

    from .._outputs import prepare_output

    if (args.file is None) == (args.example is None):
        raise ValueError("give a recording file or --example NAME (one of the two)")
    if args.example is not None:
        if args.channel not in (None, "DE"):
            raise ValueError(f"--example {args.example} is the drive-end (DE) channel only; "
                             f"--channel {args.channel} does not apply")
        args.file, args.channel = jb.example_path(args.example), None
    if args.plot is not None:
        prepare_output(args.plot, suffixes=(".png", ".pdf", ".svg"), what="--plot")
    if not 0 < args.alpha < 1:
        raise ValueError(f"--alpha must be between 0 and 1, got {args.alpha:g}")
    rec = jb.load_recording(args.file, args.channel, args.fs)
    fs = args.fs or rec.fs
    if fs is None:
        raise ValueError(f"{args.file.name}: sampling rate unknown: pass --fs")
    bearing = args.bearing or rec.bearing or "cwru-6205-de"
    geometry = jb.get_bearing(bearing)
    settings = jb.DiagnosisSettings(alpha=args.alpha, methods=_methods(args.methods))
    from ..diagnosis._diagnose import min_duration

    need = min_duration(settings)  # diagnose's own limit, checked before asking for a speed
    if rec.signal.shape[0] / fs < need:
        raise ValueError(f"{args.file.name}: record too short: {rec.signal.shape[0] / fs:.3g} s; "
                         f"diagnosis needs at least {need:.3g} s (a FEMTO snapshot is 0.1 s)")
    angle = _angle(args, rec, fs)
    rpm = rpm_source = estimate = None
    blind = False  # the speed was found in the record without a guess
    try:  # the diagnosis's refusals name the file
        if angle is not None:
            result = jb.diagnose_order_domain(rec.signal, fs, angle, geometry, settings)
            rpm = result.shaft_hz * 60.0
        else:
            rpm, rpm_source, estimate = _shaft_rpm(args, rec, fs)
            blind = estimate is not None and estimate.range_hz is not None
            result = jb.diagnose(rec.signal, fs, rpm / 60.0, geometry, settings)
    except ValueError as err:
        name = args.file.name
        text = str(err) if str(err).startswith(name) else f"{name}: {err}"
        if blind:
            text += (f" (the {rpm:.1f} rpm were found in the record without a guess and may "
                     "be another line series': pass --rpm)")
        raise ValueError(text) from None
    if angle is None and estimate is None:  # a stated speed, checked once it diagnosed
        estimate = _check_stated_speed(args, rec, fs, rpm, rpm_source)
    if args.plot is not None:
        from ..plot._figures import plot_diagnosis, plot_order_diagnosis

        title = f"{args.file.name} ({rec.channel}), {rpm:g} rpm"
        if angle is not None:
            plot_order_diagnosis(rec.signal, fs, angle, geometry, result,
                                 title=title + " mean, order-tracked", path=args.plot)
        else:
            plot_diagnosis(rec.signal, fs, geometry, result, title=title, path=args.plot)
    if result.fault != "normal" and abs(result.line_deviation_percent) > 1.0:
        edge = result.evidence[result.fault]["at_search_edge"]
        confirmed = (angle is None and estimate is not None and estimate.reliable
                     and abs(estimate.shaft_hz * 60.0 / rpm - 1) < 0.005)
        if edge:
            why = "at the edge of the +-3 % speed search, so the call is suspect"
        elif blind:
            why = ("the speed was found in the record without a guess, so it may be another "
                   "line series': pass --rpm")
        elif confirmed and result.fault == "ball":
            why = (f"the shaft harmonics confirm {rpm:g} rpm, and balls slip by 1-2 %: "
                   "expected")
        elif confirmed:
            why = (f"the shaft harmonics confirm {rpm:g} rpm, so the offset is the lines' "
                   "own (slip), or they are another family's")
        else:
            why = "the stated speed may be off by that much"
        print(f"jaxbearing diagnose: warning: the {result.fault} lines sit "
              f"{result.line_deviation_percent:+.2f} % from theory at {rpm:g} rpm: " + why,
              file=sys.stderr)
    if args.json:
        out = result.to_json() | {"file": str(args.file), "channel": rec.channel,
                                  "rpm": rpm, "bearing": bearing, "label": rec.label,
                                  "domain": "order" if angle is not None else "time"}
        if angle is None:
            out |= {"rpm_source": rpm_source,
                    "rpm_estimate": estimate.shaft_hz * 60 if estimate is not None
                    and estimate.reliable else None}
        else:  # the mean speed of the order tracking
            out |= {"rpm_source": "profile" if args.speed_profile else "encoder",
                    "rpm_estimate": None}
        print(json.dumps(out, default=lambda v: None if v is None else float(v)))
    else:
        ff = result.fault_frequency_hz
        if ff and angle is not None:
            ev = result.evidence[result.fault]
            line = (f"order {ev['first_line_order']:.4f} vs theory "
                    f"{ev['theoretical_order']:.4f} (order-tracked, mean {rpm:g} rpm; "
                    f"found in the {result.method} band)")
        elif ff:
            line = (f"{ff:.2f} Hz vs theory {result.theoretical_frequency_hz:.2f} Hz "
                    f"(speed factor {result.speed_scale:.4f}; found in the {result.method} "
                    "band)")
        else:
            line = "no family significant"
        print(f"{args.file.name}: {result.fault}: {line}; band "
              f"{result.band_hz[0]:.0f}-{result.band_hz[1]:.0f} Hz")
        if angle is None:
            source = {"option": "--rpm", "file": "the file's",
                      "signal": "from the record's shaft harmonics, "
                      + ("found without a guess" if blind else "near the nominal speed")
                      }[rpm_source]
            print(f"at {rpm:.1f} rpm ({source}); channel {rec.channel}; geometry {bearing}")
        print(f"p-values (significant below alpha/3 = {result.alpha / 3:.3g}): "
              + ", ".join(f"{k} {_p(v)}" for k, v in result.p_values.items())
              + (" [order domain]" if angle is not None else ""))
        if len(result.significant) > 1:
            both = "both" if len(result.significant) == 2 else "all"
            print(f"note: {', '.join(result.significant)} are {both} significant; a strong "
                  "fault makes other families' combs meet its harmonics (3 BPFO and "
                  "2 BPFI differ by 0.7 %), so this is not evidence of several faults")
    return 0


def _shaft_rpm(args, rec, fs):
    """`(rpm, source, estimate)`: the speed to diagnose at, where it came from ("option",
    "file" or "signal"), and, for "signal", the shaft-harmonic estimate near the file's
    nominal speed (a file with no speed, CWRU-named; None otherwise)."""
    import jaxbearing as jb

    name = args.file.name
    rpm, source = (args.rpm, "option") if args.rpm else (rec.rpm, "file")
    if rpm is None:
        nominal = (rec.extra or {}).get("nominal_rpm")
        if nominal is None:
            return _find_rpm(args, rec, fs)
        try:
            est = jb.estimate_shaft_speed(rec.signal, fs, nominal / 60.0)
        except ValueError as err:
            raise ValueError(f"{name}: the file states no shaft speed, and it cannot be "
                             f"estimated ({err}): pass --rpm") from None
        if not est.reliable:
            raise ValueError(f"{name}: the file states no shaft speed, and its spectrum "
                             f"shows no clear shaft harmonics within 10 % of the nominal "
                             f"{nominal:g} rpm: pass --rpm")
        print(f"jaxbearing diagnose: warning: {name} states no shaft speed; "
              f"{est.shaft_hz * 60:.1f} rpm from its shaft harmonics (near the nominal "
              f"{nominal:g} rpm of its load)", file=sys.stderr)
        return est.shaft_hz * 60.0, "signal", est
    return rpm, source, None


def _find_rpm(args, rec, fs):
    """The speed of a file that states none and has no nominal speed: `find_shaft_speed`
    within `--rpm-range`, or an error that asks for `--rpm`."""
    import jaxbearing as jb

    name = args.file.name
    span = None if args.rpm_range is None else tuple(v / 60.0 for v in args.rpm_range)
    if span is not None and not span[0] < span[1]:
        raise ValueError(f"--rpm-range {args.rpm_range[0]:g} {args.rpm_range[1]:g}: the "
                         "low end must be below the high end")
    try:
        est = jb.find_shaft_speed(rec.signal, fs, span)
    except ValueError as err:
        raise ValueError(f"{name}: the file states no shaft speed, and it cannot be found "
                         f"from the record ({err}): pass --rpm, or --speed-profile for "
                         "variable speed") from None
    where = f"{est.range_hz[0] * 60:.4g}-{est.range_hz[1] * 60:.4g} rpm"
    if span is None and est.range_hz[0] > 5.0 * (1 + 1e-9):  # raised by the length
        where += (f" (20 revolutions of this {rec.signal.shape[0] / fs:.3g} s record need "
                  f"at least {est.range_hz[0] * 60:.4g} rpm)")
    if not est.reliable:
        raise ValueError(f"{name}: the file states no shaft speed, and its spectrum shows no "
                         f"clear series of shaft harmonics in {where}: pass --rpm, or "
                         "--speed-profile for variable speed")
    print(f"jaxbearing diagnose: warning: {name} states no shaft speed; "
          f"{est.shaft_hz * 60:.1f} rpm from its shaft harmonics, found in {where} without "
          "a guess (on 10 s CWRU records such a search takes another line series, 0.2 to "
          "2.6 times the speed, on 6 of 120 channels): pass --rpm if you know it",
          file=sys.stderr)
    return est.shaft_hz * 60.0, "signal", est


def _check_stated_speed(args, rec, fs, rpm, source):
    """Warn where a stated speed contradicts the file's or the record's shaft harmonics;
    the estimate near it (None where the record is too short for one)."""
    import jaxbearing as jb

    if source == "option" and rec.rpm and abs(rpm / rec.rpm - 1) > 0.01:
        print(f"jaxbearing diagnose: warning: --rpm {rpm:g} differs from the "
              f"{rec.rpm:g} rpm the file states, by {100 * (rpm / rec.rpm - 1):+.1f} %",
              file=sys.stderr)
    try:
        est = jb.estimate_shaft_speed(rec.signal, fs, rpm / 60.0)
    except ValueError:  # too short, or harmonics above fs/2: no check, the speed stands
        return None
    # 1 %, or one bin of the fundamental where the record is short (2 s CWRU records:
    # estimates up to 1.02 % low, a bin is 1.7 %).
    allowed = max(0.01, fs / rec.signal.shape[0] / (rpm / 60.0))
    if est.reliable and abs(est.shaft_hz * 60.0 / rpm - 1) > allowed:
        print(f"jaxbearing diagnose: warning: the shaft harmonics put the speed at "
              f"{est.shaft_hz * 60:.1f} rpm, {100 * (est.shaft_hz * 60 / rpm - 1):+.2f} % "
              f"from the {source}'s {rpm:g} rpm", file=sys.stderr)
    elif _check_double_or_half(rec, fs, rpm, source, est):
        return None  # the harmonics near the stated speed confirm nothing
    return est


def _check_double_or_half(rec, fs, rpm, source, est):
    """Warn where the shaft's harmonics say twice or half the stated speed (a wrong
    sampling rate scales every line), and say whether it warned: twice, when the stated
    speed's odd harmonics 1 and 3 are both missing and the doubled speed has clear
    harmonics of its own; half, when the halved speed shows at least two of its odd
    harmonics 1, 3, 5 (lines the stated speed cannot explain)."""
    import jaxbearing as jb

    found = set(est.harmonics_found)
    for factor, what in ((2.0, "twice"), (0.5, "half")):
        try:
            other = jb.estimate_shaft_speed(rec.signal, fs, factor * rpm / 60.0)
        except ValueError:
            continue
        odd = set(other.harmonics_found) & {1, 3, 5}
        if other.reliable and ((factor == 2.0 and not found & {1, 3})
                               or (factor == 0.5 and len(odd) >= 2)):
            print(f"jaxbearing diagnose: warning: the shaft's harmonics sit at "
                  f"{other.shaft_hz * 60:.1f} rpm, {what} the {source}'s {rpm:g} rpm: check "
                  f"the sampling rate ({fs:g} Hz) and the speed", file=sys.stderr)
            return True
    return False


def _p(v):
    return "< 1e-300" if v == 0 else f"{v:.2g}"


def _angle(args, rec, fs):
    """The shaft angle per sample under variable speed, or None for constant speed."""
    import numpy as np

    import jaxbearing as jb

    if args.speed_profile is not None:
        if args.rpm is not None:
            raise ValueError("give --rpm or --speed-profile, not both")
        t_s, rpm = _read_profile(args.speed_profile)
        return jb.angle_from_profile(t_s, rpm, rec.signal.shape[0], fs)
    if "tacho" in rec.extra and args.rpm is None:
        t = np.arange(rec.signal.shape[0]) / fs
        return jb.angle_from_tacho(t, rec.extra["tacho"], rec.extra.get("pulses_per_rev", 1))
    return None


def _read_profile(path):
    import csv

    import numpy as np

    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        raise ValueError(f"--speed-profile {path}: {e.strerror}") from None
    if not rows or not {"t_s", "rpm"} <= set(rows[0]):
        raise ValueError(f"--speed-profile {path}: needs a header with columns t_s,rpm")
    try:
        t_s = np.array([float(r["t_s"]) for r in rows])
        rpm = np.array([float(r["rpm"]) for r in rows])
    except (TypeError, ValueError):
        raise ValueError(f"--speed-profile {path}: t_s and rpm must be numbers") from None
    return t_s, rpm
