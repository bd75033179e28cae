"""Real measured excerpts shipped inside the package, so that the main jobs and the
notebooks run on a fresh install with no data set around (`examples/README.md` gives
their provenance and checksums). The full records come with `fetch_cwru` (one) and
`fetch_cwru_set` (the 41 the experiments read)."""

import pathlib

from ._recording import Recording


EXAMPLES_DIR = pathlib.Path(__file__).parent / "examples"
EXAMPLES = {  # the recordings
    "inner": "cwru_inner.npz",
    "outer": "cwru_outer.npz",
    "ball": "cwru_ball.npz",
    "normal": "cwru_normal.npz",
}
# and the Paris-law tutorial's crack measurements (cycles, crack_m), for `jaxbearing rul`
_FILES = EXAMPLES | {"paris": "paris_tutorial.csv"}


def example_path(name: str) -> pathlib.Path:
    """Path of the shipped file `name`: a recording of `EXAMPLES`, or `"paris"`, the
    Paris-law tutorial's 16 crack measurements (CSV with columns `cycles`, `crack_m`)."""
    if name not in _FILES:
        raise ValueError(f"no example {name!r}; examples: {', '.join(_FILES)}")
    return EXAMPLES_DIR / _FILES[name]


def example_recording(name: str) -> Recording:
    """A shipped excerpt of a real CWRU record, drive-end channel, in g: `"inner"`
    (IR007, 0 hp), `"outer"` (OR007@6, 0 hp), `"ball"` (B021, 0 hp), 2 s at 12 kHz each,
    and `"normal"` (the normal baseline, 0 hp), 1 s at 48 kHz."""
    from ._auto import load_recording

    if name not in EXAMPLES:
        raise ValueError(f"no example recording {name!r}; recordings: {', '.join(EXAMPLES)}")
    return load_recording(example_path(name))
