"""`load_recording`: read any supported file by its layout."""

import pathlib
import zipfile

import numpy as np

from ._cwru import load_cwru
from ._femto import load_femto_snapshot
from ._ottawa import load_ottawa
from ._paderborn import load_paderborn
from ._recording import Recording, as_signal, read_mat, read_text


def _load_npz(path: pathlib.Path, fs_given: float | None = None) -> Recording:
    if not zipfile.is_zipfile(path):
        size = path.stat().st_size
        what = "an empty file" if size == 0 else f"{size} bytes that are no zip archive"
        raise ValueError(f"{path.name}: not an .npz archive ({what}); `jaxbearing simulate "
                         "--out` writes one")
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as err:
        raise ValueError(f"{path.name}: cannot read as .npz ({err})") from None
    with data:
        key = _signal_key(path, data)
        if "fs" not in data and fs_given is None:
            raise ValueError(f"{path.name}: the .npz has no 'fs' entry: pass the sampling "
                             "rate (--fs)")
        try:
            bearing = str(data["bearing"]) if "bearing" in data else None
            fault = str(data["fault"]) if "fault" in data else None
            fs = float(data["fs"]) if "fs" in data else float(fs_given)
            rpm = float(data["rpm"]) if "rpm" in data else None
            signal = as_signal(data[key], f"{path.name}:{key}")
        except (TypeError, ValueError, OSError, zipfile.BadZipFile, EOFError) as err:
            raise ValueError(f"{path.name}: unreadable or malformed entry ({err})") from None
        for name, value in (("fs", fs), ("rpm", rpm)):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise ValueError(f"{path.name}: '{name}' must be a positive number, got "
                                 f"{value:g}")
        extra = {}
        if "tacho" in data:  # a tacho or encoder channel: `diagnose` order-tracks from it
            extra["tacho"] = as_signal(data["tacho"], f"{path.name}:tacho")
            if extra["tacho"].shape != signal.shape:
                raise ValueError(f"{path.name}: 'tacho' has {extra['tacho'].size} samples, "
                                 f"the signal {signal.size}")
            ppr = float(data["pulses_per_rev"]) if "pulses_per_rev" in data else 1.0
            if not (ppr >= 1 and ppr == int(ppr)):
                raise ValueError(f"{path.name}: 'pulses_per_rev' must be a whole number "
                                 f">= 1, got {ppr:g}")
            extra["pulses_per_rev"] = int(ppr)
        label = {"outer": "outer_race", "inner": "inner_race", "ball": "ball",
                 "none": "normal"}.get(fault)
        # Measured excerpts (`example_recording`) state their label, unit and channel.
        label = str(data["label"]) if "label" in data else label
        unit = str(data["unit"]) if "unit" in data else "m/s^2"
        channel = str(data["channel"]) if "channel" in data else "acceleration"
        return Recording(signal, fs, rpm, channel, unit, label, bearing, str(path), extra)


_NPZ_META = ("fs", "rpm", "bearing", "fault", "label", "unit", "channel", "tacho",
             "pulses_per_rev")


def _signal_key(path, data) -> str:
    """The entry holding the signal: 'acceleration' (as `jaxbearing simulate` writes it),
    else the one entry that is not metadata (e.g. `np.savez(path, x)`'s 'arr_0')."""
    if "acceleration" in data:
        return "acceleration"
    others = [k for k in data if k not in _NPZ_META]
    if len(others) != 1:
        raise ValueError(f"{path.name}: an .npz needs its signal as 'acceleration' (or as its "
                         f"only entry besides {', '.join(_NPZ_META)}); has {list(data)}")
    return others[0]


def _load_plain_csv(path: pathlib.Path, fs: float | None) -> Recording:
    """One column of samples, an optional header line; the rate from the user."""
    lines = [ln for ln in read_text(path).splitlines() if ln.strip()]
    try:
        float(lines[0].split(",")[0])
    except (ValueError, IndexError):
        lines = lines[1:]  # a header
    try:
        values = np.array([float(ln) for ln in lines])
    except ValueError:
        raise ValueError(f"{path.name}: a .csv is read as a FEMTO acc file (6 columns) or "
                         "as one column of samples (a header line allowed); this is "
                         "neither") from None
    if fs is None:
        raise ValueError(f"{path.name}: one column of samples: pass the sampling rate (--fs)")
    return Recording(as_signal(values, path.name), float(fs), None, "column", "unknown",
                     None, None, str(path))


def _agree(rec: Recording, fs: float | None, where: str) -> Recording:
    """`fs` given by the user must not contradict the rate the file documents."""
    if fs is not None and not abs(fs - rec.fs) <= 1e-6 * rec.fs:
        raise ValueError(f"{pathlib.Path(rec.source).name}: fs = {fs:g} Hz contradicts the "
                         f"file's {rec.fs:g} Hz ({where}); leave fs out")
    return rec


def _columns(path) -> int:
    """Columns of a .csv's first line (`,` or `;` separated)."""
    with open(path, newline="", errors="replace") as fh:
        first = fh.readline()
    return max(first.count(","), first.count(";")) + 1


def load_recording(path, channel: str | None = None, fs: float | None = None) -> Recording:
    """Load a CWRU, Paderborn or Ottawa `.mat`, a FEMTO `acc_*.csv`, a `.csv` of one column
    of samples (a header line allowed; `fs` required), or an `.npz` (the signal as
    `acceleration` or as its only array; `fs` from the file or the argument; optional
    `rpm`, `bearing`, `label`, `unit`, `channel`, and `tacho` with `pulses_per_rev`, a
    tacho or encoder channel of the signal's length), recognised by extension and
    content."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not a recording file")
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        if channel not in (None, "acceleration"):
            raise ValueError(f"{path.name}: an .npz holds one channel, 'acceleration'; "
                             f"--channel {channel} does not apply")
        return _agree(_load_npz(path, fs), fs, "its 'fs' entry")
    if suffix == ".csv":
        if _columns(path) == 1:
            if channel is not None:
                raise ValueError(f"{path.name}: one column of samples; --channel {channel} "
                                 "does not apply")
            return _load_plain_csv(path, fs)
        return _agree(load_femto_snapshot(path, channel or "horizontal"), fs,
                      "FEMTO records at 25.6 kHz")
    if suffix != ".mat":
        raise ValueError(f"{path.name}: unknown file type {suffix!r} (.mat, .csv or .npz)")
    data = read_mat(path)
    keys = [k for k in data if not k.startswith("__")]
    if any(k.endswith("_time") for k in keys):
        return load_cwru(path, channel, fs)
    if "Channel_1" in keys:
        return _agree(load_ottawa(path), fs, "Ottawa records at 200 kHz")
    if len(keys) == 1 and getattr(np.asarray(data[keys[0]]).dtype, "names", None):
        return _agree(load_paderborn(path, channel or "vibration_1"), fs,
                      "Paderborn records at 64 kHz")
    raise ValueError(f"{path.name}: unknown .mat layout (variables: {keys}); expected CWRU "
                     "(X###_DE_time), Paderborn (one struct) or Ottawa (Channel_1)")
