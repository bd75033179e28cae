"""`load_recording`: read any supported file by its layout."""

import pathlib

import numpy as np

from ._cwru import load_cwru
from ._femto import load_femto_snapshot
from ._ottawa import load_ottawa
from ._paderborn import load_paderborn
from ._recording import Recording, as_signal, read_mat


def _load_npz(path: pathlib.Path) -> Recording:
    with np.load(path) as data:
        if "acceleration" not in data or "fs" not in data:
            raise ValueError(f"{path.name}: an .npz needs 'acceleration' and 'fs' "
                             f"(as written by `jaxbearing simulate`); has {list(data)}")
        rpm = float(data["rpm"]) if "rpm" in data else None
        bearing = str(data["bearing"]) if "bearing" in data else None
        fault = str(data["fault"]) if "fault" in data else None
        label = {"outer": "outer_race", "inner": "inner_race", "ball": "ball",
                 "none": "normal"}.get(fault)
        return Recording(as_signal(data["acceleration"], f"{path.name}:acceleration"),
                         float(data["fs"]), rpm, "acceleration", "m/s^2", label, bearing,
                         str(path))


def load_recording(path, channel: str | None = None, fs: float | None = None) -> Recording:
    """Load a CWRU, Paderborn or Ottawa `.mat`, a FEMTO `acc_*.csv` or a `jaxbearing
    simulate` `.npz`, recognised by extension and content."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _load_npz(path)
    if suffix == ".csv":
        return load_femto_snapshot(path, channel or "horizontal")
    if suffix != ".mat":
        raise ValueError(f"{path.name}: unknown file type {suffix!r} (.mat, .csv or .npz)")
    keys = [k for k in read_mat(path) if not k.startswith("__")]
    if any(k.endswith("_time") for k in keys):
        return load_cwru(path, channel or "DE", fs)
    if "Channel_1" in keys:
        return load_ottawa(path)
    if len(keys) == 1:
        return load_paderborn(path, channel or "vibration_1")
    raise ValueError(f"{path.name}: unknown .mat layout (variables: {keys}); expected CWRU "
                     "(X###_DE_time), Paderborn (one struct) or Ottawa (Channel_1)")
