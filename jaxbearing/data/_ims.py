"""NASA / IMS bearing test 2 feature table (day CSVs of a third party; see MANIFEST)."""

import csv
import pathlib

import numpy as np


def load_ims_features(folder) -> dict[str, np.ndarray]:
    """Concatenate `Day_*.csv` in day order.

    **Returns:** `{"time": datetime64[s] array, <column>: float array, ...}`; raises when
    the time stamps are not strictly increasing or a column is missing or not numeric.
    """
    folder = pathlib.Path(folder)
    files = sorted(folder.glob("Day_*.csv"), key=lambda p: int(p.stem.split("_")[1]))
    if not files:
        raise FileNotFoundError(f"no Day_*.csv files in {folder}")
    header, rows = None, []
    for f in files:
        with f.open(newline="") as fh:
            reader = csv.reader(fh)
            h = next(reader)
            if header is None:
                header = h
            elif h != header:
                raise ValueError(f"{f.name}: columns differ from {files[0].name}")
            rows.extend(r for r in reader if r)
    if "Bearing1_RMS" not in header:
        raise ValueError(f"{files[0].name}: no Bearing1_RMS column (columns: {header})")
    time = np.asarray([np.datetime64(r[0].replace(" ", "T")) for r in rows], "datetime64[s]")
    if np.any(np.diff(time) <= np.timedelta64(0, "s")):
        raise ValueError("IMS time stamps are not strictly increasing")
    out = {"time": time}
    for j, name in enumerate(header[1:], start=1):
        try:
            out[name] = np.asarray([float(r[j]) for r in rows])
        except (ValueError, IndexError):
            raise ValueError(f"column {name!r} is not numeric in every row") from None
    return out
