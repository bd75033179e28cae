import gc
import os
import pathlib

import jax
import pytest


# float64: deflections are microns, and the energy and gradient tests need it.
jax.config.update("jax_enable_x64", True)


@pytest.fixture(autouse=True, scope="module")
def _free_compiled_code():
    """Free each test file's compiled executables when the file is done.

    A worker runs many files; XLA keeps every executable they compiled (with their
    LLVM buffers) until the process ends, and a worker that reached several GB this
    way crashed in CI beside another one compiling.
    """
    yield
    jax.clear_caches()
    gc.collect()


@pytest.fixture
def getkey():
    """A fresh, deterministic PRNG key per call."""
    counter = iter(range(10_000))

    def _getkey():
        return jax.random.key(next(counter))

    return _getkey


@pytest.fixture(scope="session")
def data_dir():
    """The real-data folder: $JAXBEARING_DATA, default ../shared/data."""
    root = pathlib.Path(__file__).resolve().parents[1]
    path = pathlib.Path(os.environ.get("JAXBEARING_DATA", root.parent / "shared" / "data"))
    if not path.is_dir():
        pytest.skip(f"real data not found at {path}")
    return path
