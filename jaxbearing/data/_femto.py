"""FEMTO-ST / PRONOSTIA run-to-failure data (IEEE PHM 2012 challenge).

Each `acc_xxxxx.csv` snapshot holds 2560 rows (0.1 s at 25.6 kHz) of six columns: hour,
minute, second, microsecond, horizontal and vertical acceleration in g. Bearing1_4 uses
`;` as separator, the others `,`. Operating condition by bearing name: 1 = 1800 rpm /
4000 N, 2 = 1650 rpm / 4200 N, 3 = 1500 rpm / 5000 N.
"""

import csv
import pathlib
import re

import numpy as np

from ._recording import Recording, as_signal, read_text


FS = 25_600.0
FEMTO_FS = FS  # the public name
CONDITIONS = {1: (1800.0, 4000.0), 2: (1650.0, 4200.0), 3: (1500.0, 5000.0)}
_BEARING = re.compile(r"Bearing(?P<cond>[123])_(?P<idx>\d+)")


def load_femto_snapshot(path, channel: str = "horizontal") -> Recording:
    """Load one FEMTO acceleration snapshot (`,` or `;` separated)."""
    if channel not in ("horizontal", "vertical"):
        raise ValueError(f"channel must be 'horizontal' or 'vertical', got {channel!r}")
    path = pathlib.Path(path)
    text = read_text(path)
    first = text.split("\n", 1)[0]
    delimiter = ";" if first.count(";") > first.count(",") else ","
    try:
        table = np.loadtxt(text.splitlines(), delimiter=delimiter, ndmin=2)
    except ValueError as err:
        raise ValueError(f"{path.name}: not a FEMTO acc file ({err})") from None
    if table.shape[1] != 6:
        raise ValueError(f"{path.name}: expected 6 columns (h, min, s, us, horizontal, "
                         f"vertical), got {table.shape[1]}")
    column = 4 if channel == "horizontal" else 5
    signal = as_signal(table[:, column], f"{path.name}:{channel}")
    m = _BEARING.search(str(path))
    rpm, load = CONDITIONS[int(m["cond"])] if m else (None, None)
    extra = {"load_n": load, "bearing_name": m[0] if m else None,
             "time_of_day_s": float(table[0, 0] * 3600 + table[0, 1] * 60 + table[0, 2]
                                    + table[0, 3] * 1e-6)}
    return Recording(signal, FS, rpm, channel, "g", None, "femto-pronostia", str(path), extra)


def load_femto_features(path) -> dict[str, dict[str, np.ndarray]]:
    """The per-snapshot feature table (`femto_snapshot_features.csv`), by bearing name.

    **Returns:** `{bearing: {column: array}}` with numeric columns as float arrays and
    `set` / `source_file` as string arrays, rows in snapshot order.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        required = {"set", "bearing", "snapshot", "t_elapsed_nominal_s", "h_rms_g"}
        missing = required - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path.name}: missing column(s) {sorted(missing)}")
        rows = list(reader)
    out: dict[str, dict[str, list]] = {}
    for row in rows:
        table = out.setdefault(row["bearing"], {k: [] for k in row})
        for k, v in row.items():
            table[k].append(v)
    text_columns = {"set", "bearing", "source_file"}
    result = {}
    for bearing, cols in out.items():
        table = {}
        for k, values in cols.items():
            if k in text_columns:
                table[k] = np.asarray(values)
            else:
                table[k] = np.asarray([float(v) if v != "" else np.nan for v in values])
        order = np.argsort(table["snapshot"], kind="stable")
        result[bearing] = {k: v[order] for k, v in table.items()}
    return result


# Actual RUL (s) of the 11 test bearings after their truncation point, from the
# challenge's details document (IEEE PHM 2012); used only to score predictions.
FEMTO_TEST_RUL_S = {
    "Bearing1_3": 5730.0, "Bearing1_4": 339.0, "Bearing1_5": 1610.0, "Bearing1_6": 1460.0,
    "Bearing1_7": 7570.0, "Bearing2_3": 7530.0, "Bearing2_4": 1390.0, "Bearing2_5": 3090.0,
    "Bearing2_6": 1290.0, "Bearing2_7": 580.0, "Bearing3_3": 820.0,
}
FEMTO_LEARNING = ("Bearing1_1", "Bearing1_2", "Bearing2_1", "Bearing2_2", "Bearing3_1",
            "Bearing3_2")


def femto_split(table: dict) -> tuple[dict, dict]:
    """`(learning, test)` from a `load_femto_features` table. Test bearings keep only
    the rows flagged `in_truncated_test_set == 1` (the data the challenge gave): a
    prognosis never sees a test bearing beyond its truncation point. Raises when a
    learning or test bearing is missing."""
    missing = [b for b in (*FEMTO_LEARNING, *FEMTO_TEST_RUL_S) if b not in table]
    if missing:
        raise ValueError(f"FEMTO feature table lacks bearing(s) {missing}")
    learning = {b: table[b] for b in FEMTO_LEARNING}
    test = {}
    for b in FEMTO_TEST_RUL_S:
        cols = table[b]
        if "in_truncated_test_set" not in cols:
            raise ValueError("FEMTO feature table lacks the in_truncated_test_set column")
        keep = cols["in_truncated_test_set"] == 1
        if not np.any(keep):
            raise ValueError(f"{b}: no rows flagged in_truncated_test_set = 1")
        last = int(np.flatnonzero(keep)[-1])
        if not np.all(keep[: last + 1]):
            raise ValueError(f"{b}: flagged rows are not one leading block of snapshots")
        test[b] = {k: v[keep] for k, v in cols.items()}
    return learning, test
