"""Value checks that raise a `ValueError` (or `TypeError`) naming the offending field.

Checks only look at concrete values: under `jax.jit` or `jax.vmap` the fields are tracers and
the checks are skipped here (the jitted entry points repeat the NaN check with
`eqx.error_if`). This is what lets one Module class serve both validated user input and
batched, traced parameters.
"""

import jax
import jax.numpy as jnp
import numpy as np


def is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def show(x) -> str:
    """A value as a user wrote it: `-1000` for a scalar of any array type, `[1, 2]` for a
    short vector; never `Array([...], dtype=float64)`."""
    if x is None or isinstance(x, str):
        return repr(x)
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return repr(x)
    if arr.size == 1:
        return f"{arr.item():g}"
    flat = ", ".join(f"{v:g}" for v in arr.ravel()[:6])
    return f"[{flat}{', ...' if arr.size > 6 else ''}] (shape {arr.shape})"


def _values(name: str, x) -> np.ndarray | None:
    if not is_concrete(x):
        return None
    if x is None or isinstance(x, str | bytes):
        raise TypeError(f"{name} must be a number, got {x!r}")
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {x!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {show(x)} (NaN or inf)")
    return arr


def check_finite(name: str, x) -> None:
    _values(name, x)


def check_positive(name: str, x) -> None:
    arr = _values(name, x)
    if arr is not None and not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {show(x)}")


def check_nonnegative(name: str, x) -> None:
    arr = _values(name, x)
    if arr is not None and not np.all(arr >= 0):
        raise ValueError(f"{name} must be >= 0, got {show(x)}")


def check_range(name: str, x, lo: float, hi: float, *, closed_hi: bool = False) -> None:
    arr = _values(name, x)
    if arr is None:
        return
    ok = (arr >= lo) & ((arr <= hi) if closed_hi else (arr < hi))
    if not np.all(ok):
        bracket = "]" if closed_hi else ")"
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}{bracket}, got {show(x)}")


def check_key(name: str, key) -> None:
    """`key` must be a JAX PRNG key (`jax.random.key(seed)`, or a legacy `PRNGKey`)."""
    if not is_concrete(key):
        return
    typed = isinstance(key, jax.Array) and jnp.issubdtype(key.dtype, jax.dtypes.prng_key)
    legacy = (isinstance(key, jax.Array | np.ndarray) and key.dtype == np.uint32
              and key.shape[-1:] == (2,))
    if not (typed or legacy):
        raise TypeError(f"{name} must be a JAX PRNG key such as jax.random.key(0), got "
                        f"{type(key).__name__} {show(key)}")


def check_band(name: str, band, fs: float | None = None) -> tuple[float, float]:
    """A frequency band `(lo, hi)` in Hz with `0 <= lo < hi` (and `hi <= fs / 2` when `fs`
    is given); returned as two floats."""
    try:
        lo, hi = (float(v) for v in band)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two numbers (lo, hi) in Hz, got {band!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ValueError(f"{name} must be finite, got ({lo:g}, {hi:g}) Hz")
    if lo < 0:
        raise ValueError(f"{name} starts below 0 Hz: ({lo:g}, {hi:g}) Hz")
    if not hi > lo:
        raise ValueError(f"{name} is empty or inverted: ({lo:g}, {hi:g}) Hz needs lo < hi")
    if fs is not None and hi > fs / 2 * (1 + 1e-9):
        raise ValueError(f"{name} ({lo:g}, {hi:g}) Hz reaches above the Nyquist frequency "
                         f"{fs / 2:g} Hz of fs = {fs:g} Hz")
    return lo, hi


CHAIN_METHODS = ("vectorized", "parallel", "sequential")


def check_chain_method(chain_method: str) -> str:
    """NumPyro's ways to run several chains: `"vectorized"` (one program, the chains a
    batch axis; the default), `"parallel"` (one chain per device, NumPyro's `pmap`: with
    several devices, e.g. GPUs or `XLA_FLAGS=--xla_force_host_platform_device_count=4`
    on a CPU; with fewer devices than chains NumPyro warns and runs them one after
    another) or `"sequential"`."""
    if chain_method not in CHAIN_METHODS:
        raise ValueError(f"chain_method must be one of {CHAIN_METHODS}, got {chain_method!r}")
    return chain_method


def check_nuts_settings(*, target_accept, num_samples, num_warmup, num_chains,
                        max_tree_depth) -> None:
    """NUTS's settings in their ranges, before anything compiles: a target acceptance
    outside (0, 1) freezes the chains without a divergence to show it."""
    if not 0 < target_accept < 1:
        raise ValueError(f"target_accept must lie in (0, 1), got {target_accept!r}")
    for name, v, low in (("num_samples", num_samples, 1), ("num_warmup", num_warmup, 0),
                         ("num_chains", num_chains, 1), ("max_tree_depth", max_tree_depth, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")


def check_cells(name: str, cells, minimum: int, why: str) -> None:
    """A grid move's number of cells: None (no move) or an integer >= `minimum`; `why`
    says what fewer would cost."""
    if cells is not None and (isinstance(cells, bool)
                              or not isinstance(cells, (int, np.integer)) or cells < minimum):
        raise ValueError(f"{name} must be an integer >= {minimum} or None, got {cells!r} "
                         f"({why})")
