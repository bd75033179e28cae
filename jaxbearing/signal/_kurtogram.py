r"""The kurtogram (Antoni 2007): spectral kurtosis over a dyadic / 1/3-dyadic band tree.

Level $k$ splits $[0, f_s/2]$ into $2^k$ bands of width $f_s/2^{k+1}$, and the
intermediate level $k + 0.6$ into $3 \cdot 2^{k-1}$ bands of width $f_s/(3 \cdot 2^k)$, as
in Antoni's fast kurtogram. For each band, the complex envelope $c$ is the inverse FFT of
the band's own FFT bins (an exact, decimated band-pass). Its spectral kurtosis is
$\langle |c|^4 \rangle / \langle |c|^2 \rangle^2 - 2$: zero for Gaussian noise, large for
impulses. This FFT form computes the same quantity as Antoni's filter-bank tree, with one
batched inverse FFT per level instead of a cascade of filters. All bands of a level are
vectorised, and the whole map is jittable and batchable over signals of one length.

??? cite "Reference"
    J. Antoni, "Fast computation of the kurtogram for the detection of transient faults",
    Mechanical Systems and Signal Processing 21 (2007) 108-124.
"""

import operator

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._checks import check_nonnegative, is_concrete
from ._filters import check_spectrum_args


class Kurtogram(eqx.Module):
    """Spectral kurtosis of every candidate band, and the selected band.

    - `level`, `lo`, `hi`: per candidate (static tuples): level number and edges in Hz.
    - `sk`: spectral kurtosis per candidate (JAX), `-inf` where the band was not allowed.
    - `best_lo`, `best_hi`, `best_sk`: the allowed band of largest spectral kurtosis.
    """

    level: tuple = eqx.field(static=True)
    lo: tuple = eqx.field(static=True)
    hi: tuple = eqx.field(static=True)
    sk: Float[Array, "... bands"]
    best_lo: Float[Array, "..."]
    best_hi: Float[Array, "..."]
    best_sk: Float[Array, "..."]


def kurtogram_layout(fs, max_level):
    """`(level, width in Hz, band starts in Hz)` of every level of the tree."""
    groups = []  # (level, width, starts in Hz)
    for k in range(max_level + 1):
        widths = [(float(k), fs / 2 ** (k + 1))]
        if k >= 1:
            widths.append((k + 0.6, fs / (3 * 2**k)))
        for level, width in widths:
            count = int(round((fs / 2) / width))
            groups.append((level, width, np.arange(count) * width))
    return groups


def _validate(x, fs, max_level, min_bandwidth, fmin, fmax):
    try:
        level = operator.index(max_level)  # int or numpy integer, not 2.0 or True
    except TypeError:
        level = -1
    if isinstance(max_level, bool) or level < 0:
        raise ValueError(f"max_level must be an integer >= 0, got {max_level!r}")
    max_level = level
    check_spectrum_args(x, fs)
    for name, value in (("min_bandwidth", min_bandwidth), ("fmin", fmin), ("fmax", fmax)):
        if value is not None:
            check_nonnegative(name, value)
    if fmax is not None and is_concrete(fs) and fmax > fs / 2 * (1 + 1e-9):
        raise ValueError(f"fmax = {fmax:g} Hz is above the Nyquist frequency {fs / 2:g} Hz")
    if fmax is not None and fmin is not None and fmin > fmax:
        raise ValueError(f"fmin = {fmin:g} Hz is above fmax = {fmax:g} Hz")
    need = 12 * 2**max_level  # two bins in the narrowest (1/3-octave) band
    if np.shape(x)[-1] < need:
        raise ValueError(f"a kurtogram to level {max_level} needs at least {need} samples, "
                         f"got {np.shape(x)[-1]}: lower max_level or give a longer record")
    if is_concrete(x):
        arr = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError("signal contains NaN or inf")
        if np.any(np.std(arr, axis=-1) == 0):
            raise ValueError("signal is constant: its spectral kurtosis is undefined")
    return max_level


def tukey_window(n: int, fraction: float):
    """A Tukey window of `n` samples, `fraction` of them in its two cosine tapers (ones
    when `fraction` is 0): it takes the jump between a record's ends out of its spectrum."""
    import scipy.signal

    return jnp.asarray(np.ones(n) if fraction == 0 else scipy.signal.windows.tukey(n, fraction))


def kurtogram(
    x: Float[Array, "... n"],
    fs: float,
    *,
    max_level: int = 6,
    min_bandwidth: float = 0.0,
    fmin: float = 0.0,
    fmax: float | None = None,
    taper: float = 0.02,
) -> Kurtogram:
    """Spectral kurtosis of `x` in every band of the tree down to `max_level`.

    Bands narrower than `min_bandwidth` Hz, or reaching outside `[fmin, fmax]` Hz
    (default `fmax` = Nyquist), are computed but not eligible for `best_*`. Needs at
    least `12 * 2**max_level` samples (two bins per band), finite and not constant.

    The record is Tukey-tapered first (`taper`: the fraction of the record in the two
    cosine ends, default 0.02; 0 for none). The FFT sees the record as periodic: without
    the taper the jump from the last sample to the first is an impulse in every band, and
    on CWRU records the unrestricted kurtogram then picks 5750-6000 Hz with SK 338-1794
    (0.03 with a full-rate FIR bank, -0.04 after the taper).
    """
    max_level = _validate(x, fs, max_level, min_bandwidth, fmin, fmax)
    if not 0 <= taper < 1:
        raise ValueError(f"taper must be in [0, 1), got {taper!r}")
    x = jnp.asarray(x)
    n = x.shape[-1]
    fmax = fs / 2 if fmax is None else fmax
    x = x - jnp.mean(x, axis=-1, keepdims=True)
    x = x * tukey_window(n, taper)
    spectrum = jnp.fft.fft(x, axis=-1)
    levels, los, his, sks = [], [], [], []
    for level, width, starts in kurtogram_layout(fs, max_level):
        bins = max(int(np.floor(width / fs * n)), 2)
        first = np.floor(starts / fs * n).astype(int)
        idx = first[:, None] + np.arange(bins)[None, :]
        band_spec = jnp.take(spectrum, jnp.asarray(idx), axis=-1)  # (..., bands, bins)
        energy = jnp.abs(jnp.fft.ifft(band_spec, axis=-1)) ** 2
        sk = jnp.mean(energy**2, axis=-1) / jnp.mean(energy, axis=-1) ** 2 - 2.0
        levels.append(np.full(starts.shape, level))
        los.append(starts)
        his.append(starts + width)
        sks.append(sk)
    level, lo, hi = (np.concatenate(a) for a in (levels, los, his))
    allowed = (hi - lo >= min_bandwidth - 1e-9) & (lo >= fmin - 1e-9) & (hi <= fmax + 1e-9)
    if not allowed.any():
        raise ValueError(
            f"no kurtogram band of width >= {min_bandwidth:g} Hz fits in "
            f"[{fmin:g}, {fmax:g}] Hz at fs = {fs:g} Hz"
        )
    sk = jnp.where(jnp.asarray(allowed), jnp.concatenate(sks, axis=-1), -jnp.inf)
    best = jnp.argmax(sk, axis=-1)
    return Kurtogram(tuple(level.tolist()), tuple(lo.tolist()), tuple(hi.tolist()), sk,
                     jnp.asarray(lo)[best], jnp.asarray(hi)[best], jnp.max(sk, axis=-1))
