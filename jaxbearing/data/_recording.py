"""`Recording`: one measured vibration signal with what its file says about it."""

import dataclasses
import pathlib

import numpy as np


@dataclasses.dataclass(frozen=True)
class Recording:
    """A measured signal and its description.

    - `signal`: 1-D float64 acceleration, in the unit of the file (`unit`).
    - `fs`: sampling rate in Hz (never guessed: from the data set's documentation).
    - `rpm`: shaft speed in rpm, or None when the file does not say.
    - `channel`, `unit`, `label` (fault family if the file name says, else None),
      `bearing` (a `BEARINGS` preset name or None), `source` (the path), `extra`.
    """

    signal: np.ndarray
    fs: float
    rpm: float | None
    channel: str
    unit: str = "g"
    label: str | None = None
    bearing: str | None = None
    source: str = ""
    extra: dict = dataclasses.field(default_factory=dict)

    @property
    def shaft_hz(self) -> float | None:
        return None if self.rpm is None else self.rpm / 60.0

    @property
    def duration(self) -> float:
        return self.signal.shape[0] / self.fs


def as_signal(values, what: str) -> np.ndarray:
    """`values` as a finite 1-D float64 vector; `ValueError` naming `what` otherwise."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.ravel()
    if arr.ndim != 1:
        raise ValueError(f"{what}: expected a vector, got shape {arr.shape}")
    if arr.size < 16:
        raise ValueError(f"{what}: only {arr.size} samples (truncated file?)")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{what}: {bad} NaN or inf samples")
    return arr


def read_mat(path, **kwargs) -> dict:
    """`scipy.io.loadmat` with errors that name the file."""
    import scipy.io

    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    try:
        return scipy.io.loadmat(path, **kwargs)
    except MemoryError:
        raise
    except Exception as err:  # scipy raises several types for corrupt files
        raise ValueError(f"{path}: cannot read as a MATLAB file ({err})") from None


def read_text(path) -> str:
    """The text of a CSV-like file; `ValueError` naming the file when it is empty or not
    text (a binary `.mat` given as `--csv`, say)."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not a file")
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path.name}: not a text (CSV) file: byte {err.start} is binary "
                         f"({raw[:4]!r}...)") from None
    if not text.strip():
        raise ValueError(f"{path.name}: the file is empty")
    return text
