"""Paderborn University KAt bearing data (`.mat`, one struct per measurement).

Published layout: the file `N15_M07_F10_KA01_1.mat` holds one variable named like the file,
a struct with fields `Info`, `X`, `Y` and `Description`. `X` and `Y` are struct arrays of
channels, each with `Name`, `Type`, `Unit`, `Raster` and `Data` (a row vector). The
vibration signal is `Y` entry `vibration_1`, at 64 kHz. The name encodes the speed
(`N15` = 1500 rpm, `N09` = 900 rpm), the load torque (`M07` = 0.7 Nm), the radial force
(`F10` = 1000 N), the bearing code (`K0xx` healthy, `KAxx` outer ring, `KIxx` inner ring,
`KBxx` both) and the repetition.
"""

import pathlib
import re

import numpy as np

from ._recording import Recording, as_signal, read_mat


FS = 64_000.0
_NAME = re.compile(
    r"^N(?P<n>\d{2})_M(?P<m>\d{2})_F(?P<f>\d{2})_(?P<code>K[0-9A-Z]\w*)_(?P<rep>\d+)$"
)


def _label(code: str) -> str:
    if code.startswith("K0"):
        return "normal"
    return {"KA": "outer_race", "KI": "inner_race", "KB": "inner_and_outer_race"}.get(
        code[:2], "unknown")


def _field(struct, name, where):
    try:
        return getattr(struct, name)
    except AttributeError:
        raise ValueError(f"{where}: missing field {name!r} (not the Paderborn layout)") from None


def load_paderborn(path, channel: str = "vibration_1") -> Recording:
    """Load `channel` (default the accelerometer, `vibration_1`) of a Paderborn file."""
    path = pathlib.Path(path)
    data = read_mat(path, squeeze_me=True, struct_as_record=False)
    variables = [k for k in data if not k.startswith("__")]
    if path.stem in data:
        root = data[path.stem]
    elif len(variables) == 1:
        root = data[variables[0]]
    else:
        raise ValueError(f"{path.name}: expected one struct named {path.stem!r}, found "
                         f"{variables}")
    entries = []
    for group in ("Y", "X"):
        items = np.atleast_1d(_field(root, group, path.name))
        entries.extend(items)
    names = [str(_field(e, "Name", path.name)) for e in entries]
    if channel not in names:
        raise ValueError(f"{path.name}: no channel {channel!r}; channels: {', '.join(names)}")
    entry = entries[names.index(channel)]
    signal = as_signal(_field(entry, "Data", path.name), f"{path.name}:{channel}")
    unit = str(getattr(entry, "Unit", ""))
    info = {}
    rpm = None
    if m := _NAME.match(path.stem):
        rpm = 100.0 * int(m["n"])
        info = {"torque_nm": int(m["m"]) / 10, "radial_force_n": 100.0 * int(m["f"]),
                "bearing_code": m["code"], "repetition": int(m["rep"])}
    label = _label(info["bearing_code"]) if info else None
    return Recording(signal, FS, rpm, channel, unit or "m/s^2", label, "paderborn-6203",
                     str(path), info)
