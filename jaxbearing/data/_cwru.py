"""Case Western Reserve University bearing data (`.mat` files of the Bearing Data Center).

Each file holds `X###_DE_time`, `X###_FE_time`, sometimes `X###_BA_time` (acceleration in g,
column vectors) and `X###RPM`, where `###` is the CWRU record number. The files do not
store the sampling rate. It comes from the record's description: the "12k" and "48k"
pages, and 48 kHz for the normal baseline (`shared/data/MANIFEST.md`). This loader takes
it from the file name's prefix (`12k_...`, `48k_...`, `normal_...`) or from `fs`, and
raises an error otherwise.
"""

import math
import pathlib
import re
import warnings

from ._recording import Recording, as_signal, read_mat


_NAME = re.compile(
    r"^(?P<rate>12k|48k)_(?P<end>Drive|Fan)_End_(?P<fault>IR|OR|B)(?P<size>\d{3})"
    r"(?:@(?P<pos>\d+))?_(?P<load>\d)_(?P<num>\d+)$"
)
_NORMAL = re.compile(r"^normal_(?P<load>\d)_(?P<num>\d+)$")
_RATE = re.compile(r"^(?P<rate>12k|48k)_")
_FAULTS = {"IR": "inner_race", "OR": "outer_race", "B": "ball"}
# The motor speed CWRU's test-rig page lists for each load (hp): a nominal speed, for
# files that hold no `X###RPM` entry (the record's own speed is then estimated near it).
NOMINAL_RPM = {0: 1797.0, 1: 1772.0, 2: 1750.0, 3: 1730.0}
CHANNELS = ("DE", "FE", "BA")


def parse_cwru_name(name: str) -> dict:
    """What a CWRU file name says: rate (Hz), fault label, size (in), load (hp), number,
    faulty bearing. Empty for names that follow no known pattern."""
    stem = pathlib.Path(name).stem
    if m := _NORMAL.match(stem):
        return {"fs": 48_000.0, "label": "normal", "load_hp": int(m["load"]),
                "number": int(m["num"]), "bearing": "cwru-6205-de", "size_in": 0.0,
                "nominal_rpm": NOMINAL_RPM.get(int(m["load"]))}
    if m := _NAME.match(stem):
        return {"fs": 12_000.0 if m["rate"] == "12k" else 48_000.0,
                "label": _FAULTS[m["fault"]], "size_in": int(m["size"]) / 1000,
                "load_hp": int(m["load"]), "number": int(m["num"]),
                "nominal_rpm": NOMINAL_RPM.get(int(m["load"])),
                "position": m["pos"] and f"{m['pos']}:00",
                "bearing": "cwru-6205-de" if m["end"] == "Drive" else "cwru-6203-fe"}
    if m := _RATE.match(stem):  # an unknown name that still states its rate
        return {"fs": 12_000.0 if m["rate"] == "12k" else 48_000.0}
    return {}


def load_cwru(path, channel: str | None = None, fs: float | None = None) -> Recording:
    """Load one channel of a CWRU record.

    **Arguments:**

    - `path`: the `.mat` file.
    - `channel`: `"DE"` (drive end), `"FE"` (fan end) or `"BA"` (base plate); default:
      the sensor on the faulty bearing's housing, `"FE"` for a `..._Fan_End_...` file
      (a fault in the fan-end bearing), `"DE"` otherwise.
    - `fs`: sampling rate in Hz; required when the file name does not give it.
    """
    path = pathlib.Path(path)
    info = parse_cwru_name(path.name)
    defaulted = channel is None
    if channel is None:
        channel = "FE" if info.get("bearing") == "cwru-6203-fe" else "DE"
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    data = read_mat(path)
    keys = sorted(k for k in data if not k.startswith("__"))
    wanted = [k for k in keys if k.endswith(f"_{channel}_time")]
    if not wanted:
        hint = (" (the default for a Fan_End file, whose fault is in the fan-end bearing; "
                "channel 'DE' reads the drive-end sensor)" if defaulted and channel == "FE"
                else "")
        raise ValueError(
            f"{path.name}: no {channel} channel{hint} (keys: {', '.join(keys) or 'none'}); "
            "not a CWRU record, or this record lacks that channel"
        )
    if len(wanted) > 1:
        number = info.get("number")
        exact = [k for k in wanted if number is not None and k == f"X{number:03d}_{channel}_time"]
        if len(exact) != 1:
            raise ValueError(f"{path.name}: several {channel} channels ({wanted})")
        wanted = exact
    key = wanted[0]
    signal = as_signal(data[key], f"{path.name}:{key}")
    rpm_key = _rpm_key(keys, key, path.name)
    rpm = float(as_signal_scalar(data[rpm_key], path.name)) if rpm_key else None
    named = info.get("fs")
    if fs is None:
        fs = named
        if fs is None:
            raise ValueError(
                f"{path.name}: the sampling rate of a CWRU record is not in the file, and "
                "the name does not start with 12k_, 48k_ or normal_ (as in "
                "12k_Drive_End_IR007_0_105.mat): pass fs (12000 or 48000)"
            )
    if not (fs > 0 and math.isfinite(fs)):
        raise ValueError(f"fs must be a positive number, got {fs}")
    if named is not None and abs(fs - named) > 1e-6 * named:
        raise ValueError(f"{path.name}: fs = {fs:g} Hz contradicts the file name, which "
                         f"says {named:g} Hz; leave fs out")
    return Recording(signal, float(fs), rpm, channel, "g", info.get("label"),
                     info.get("bearing"), str(path),
                     {k: v for k, v in info.items() if k not in ("fs", "label", "bearing")}
                     | {"key": key})


def _rpm_key(keys, data_key, name) -> str | None:
    """The `X###RPM` entry of the record whose channel `data_key` is read: files that hold
    two records (two `X###` prefixes) pair each channel with its own speed."""
    rpm_keys = [k for k in keys if k.endswith("RPM")]
    prefix = data_key.split("_", 1)[0]
    if f"{prefix}RPM" in rpm_keys:
        return f"{prefix}RPM"
    if len(rpm_keys) == 1:
        warnings.warn(f"{name}: the speed entry {rpm_keys[0]} belongs to another record "
                      f"than {data_key}; it is used as the shaft speed", stacklevel=3)
        return rpm_keys[0]
    return None  # none, or several and none of this record's: the speed is unknown


def as_signal_scalar(value, name):
    import numpy as np

    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{name}: RPM entry is not a number: {value!r}") from None
    if arr.size != 1 or not np.isfinite(arr[0]) or arr[0] <= 0:
        raise ValueError(f"{name}: RPM entry is not one positive number: {value!r}")
    return arr[0]
