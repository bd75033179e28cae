r"""The cyclic spectral coherence and the improved envelope spectrum (IES).

A signal whose second-order statistics are periodic with cyclic frequency $\alpha$ (a
bearing fault: random impacts that repeat at BPFO) has a spectral correlation
$S_x(\alpha, f) \ne 0$; its coherence

$$\gamma_x(\alpha, f) = \frac{S_x(\alpha, f)}{S_x(0, f)}$$

says how much of the power at carrier frequency $f$ is modulated at $\alpha$: every
carrier counts by its own share, not by its power. Averaged over the carriers of a band,
$\frac{1}{K}\sum_k |\gamma_x(\alpha, f_k)|$ is Antoni's improved envelope spectrum.

**Estimator.** The products of Antoni's fast spectral correlation: a short-time Fourier
transform $X(i, f_k)$ (periodic Hann window of `nw` samples, carriers $\Delta f = f_s /
n_w$ apart, hop $R$), and for each carrier shift $p \ge 0$ the spectrum over frames of
$X(i, f_{k+p}) X^*(i, f_k)$:

$$\hat S(\alpha, f_k) = \frac{\sum_i v_i X(i, f_{k+p}) X^*(i, f_k) e^{-2\pi j \alpha i R / f_s}}
{\sum_i v_i \, K_w(\alpha - p\Delta f) / K_w(0)}, \qquad
K_w(\beta) = \sum_m w_m^2 \cos\big(2\pi\beta (m - n_w/2)/f_s\big),$$

$v$ a Hann taper over the frames. A product of carriers $p$ apart sees the cyclic
frequencies near $p \Delta f$ through the window's kernel $K_w$; each cyclic frequency is
read from its nearest shift, $p = \operatorname{round}(\alpha / \Delta f)$, where the
kernel keeps at least 90.5 % of its height (at half a carrier), and divided by it, with
the phase $e^{-\pi j (\alpha - p\Delta f) / \Delta f}$ that refers the frames to their
window's centre (Antoni et al. also add the
neighbouring shifts, which lowers the variance a little). The frame rate $f_s / R$ (hop
`nw // 8`) is 8 carrier spacings, beyond the kernel's reach, so nothing aliases. The
coherence divides by $\sqrt{\hat S(0, f_{k+p}) \hat S(0, f_k)}$; its carrier is $f_k +
p \Delta f / 2$.

??? cite "References"
    J. Antoni, "Cyclic spectral analysis of rolling-element bearing signals: facts and
    fictions", J. Sound Vib. 304 (2007) 497-529.
    J. Antoni, G. Xin, N. Hamzaoui, "Fast computation of the spectral correlation", MSSP
    92 (2017) 248-277 (the fast spectral correlation, and the IES).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._checks import is_concrete


class SpectralCoherence(eqx.Module):
    """`spectral_coherence`'s result.

    - `alpha_hz`: cyclic frequencies `(A,)`, 0 to `alpha_max`, `alpha_step_hz` apart
      (about `fs / n`).
    - `carrier_hz`: the carriers `(F,)`, `fs / nw` apart, 0 to `fs / 2`.
    - `coherence`: complex `(F, A)`, $\\gamma(\\alpha, f)$ between carriers `k` and
      `k + p` (`p` the shift of `alpha`), stored at carrier `k`; 0 where `k + p` is past
      Nyquist. 1 at $\\alpha = 0$.
    - `shift`: `(A,)`, the carrier shift `p` each cyclic frequency is read from, and
      `kernel` `(A,)` the calibration it was divided by, `K_w(alpha - p fs / nw) / K_w(0)`
      (0.905 to 1). With it the noise floor of `|coherence|^2` is flat in `alpha` (within
      about 2 %).
    - `psd`: the mean power of each carrier `(F,)`.
    - `nw`, `hop`: the STFT's window and hop (samples).
    """

    alpha_hz: jax.Array
    carrier_hz: jax.Array
    coherence: jax.Array
    shift: jax.Array
    kernel: jax.Array
    psd: jax.Array
    alpha_step_hz: float = eqx.field(static=True)
    nw: int = eqx.field(static=True)
    hop: int = eqx.field(static=True)


def _kernel_ratio(beta, nw, fs):
    """`K_w(beta) / K_w(0)` of a periodic Hann window of `nw` samples."""
    m = np.arange(nw)
    w2 = (0.5 - 0.5 * np.cos(2 * np.pi * m / nw)) ** 2
    k = np.cos(2 * np.pi * np.outer(np.atleast_1d(beta), m - nw / 2) / fs) @ w2
    return k / np.sum(w2)


def default_window(fs: float) -> int:
    """The power of two nearest `fs / 94 Hz` (128 at 12 kHz, 256 at 25.6 kHz, 512 at
    48 kHz): carriers about 94 Hz apart, narrower than a bearing resonance."""
    return int(2 ** round(math.log2(fs / 93.75)))


def _check(x, fs, alpha_max, nw, hop):
    if x.ndim != 1:
        raise ValueError(f"signal must be 1-D, got shape {x.shape}")
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive number, got {fs!r}")
    if not (math.isfinite(alpha_max) and 0 < alpha_max < fs / 4):
        raise ValueError(f"alpha_max must be in (0, fs/4 = {fs / 4:g}) Hz, got {alpha_max!r}")
    if nw < 8 or nw & (nw - 1):
        raise ValueError(f"nw must be a power of two of at least 8, got {nw!r}")
    if not 1 <= hop <= nw // 8:
        raise ValueError(f"hop must be in [1, nw // 8 = {nw // 8}] (a frame rate of at "
                         f"least 8 carrier spacings), got {hop!r}")
    if x.shape[0] < 8 * nw:
        raise ValueError(f"signal has {x.shape[0]} samples; at least 8 windows of {nw} "
                         "are needed")
    if is_concrete(x) and not bool(np.all(np.isfinite(np.asarray(x)))):
        raise ValueError("signal contains NaN or inf")


def spectral_coherence(x, fs: float, alpha_max: float, nw: int | None = None,
                       hop: int | None = None) -> SpectralCoherence:
    """The cyclic spectral coherence of `x` (1-D) for cyclic frequencies 0 to `alpha_max`
    Hz (see the module docstring). `nw` (a power of two) defaults to `default_window`,
    `hop` to `nw // 8`."""
    fs, alpha_max = float(fs), float(alpha_max)
    nw = default_window(fs) if nw is None else int(nw)
    hop = nw // 8 if hop is None else int(hop)
    _check(x, fs, alpha_max, nw, hop)
    n = x.shape[0]
    frames = (n - nw) // hop + 1
    n_fft = max(frames, n // hop)  # cyclic bins fs / (hop n_fft): about fs / n
    step = fs / (hop * n_fft)
    count = int(math.floor(alpha_max / step)) + 1
    alpha = np.arange(count) * step
    dfc = fs / nw
    shift = np.rint(alpha / dfc).astype(int)
    calib = _kernel_ratio(alpha - shift * dfc, nw, fs) * np.exp(
        1j * np.pi * (alpha - shift * dfc) / dfc)  # divided by: kernel and phase
    gamma, psd = _coherence(jnp.asarray(x, dtype=float), nw, hop, frames, n_fft,
                            tuple(int(p) for p in np.unique(shift)), jnp.asarray(shift),
                            jnp.asarray(calib))
    return SpectralCoherence(jnp.asarray(alpha), jnp.fft.rfftfreq(nw, 1 / fs), gamma,
                             jnp.asarray(shift), jnp.asarray(np.abs(calib)), psd, step, nw,
                             hop)


@eqx.filter_jit
def _coherence(x, nw, hop, frames, n_fft, shifts, shift, calib):
    m = jnp.arange(nw)
    w = 0.5 - 0.5 * jnp.cos(2 * jnp.pi * m / nw)
    idx = jnp.arange(frames)[:, None] * hop + m[None, :]
    stft = jnp.fft.rfft(x[idx] * w, axis=-1)  # (frames, F)
    n_car = stft.shape[1]
    taper = jnp.hanning(frames + 2)[1:-1]
    psd = jnp.sum(taper[:, None] * jnp.abs(stft) ** 2, axis=0) / jnp.sum(taper)
    count = shift.shape[0]
    bins = jnp.arange(count) % n_fft
    gamma = jnp.zeros((n_car, count), dtype=complex)
    for p in shifts:  # static: the shifts that occur, a handful
        prod = stft[:, p:] * jnp.conj(stft[:, :n_car - p])  # (frames, F - p)
        spec = jnp.fft.fft(taper[:, None] * prod, n=n_fft, axis=0)[bins] / jnp.sum(taper)
        norm = jnp.sqrt(psd[p:] * psd[:n_car - p])
        g = spec.T / jnp.maximum(norm[:, None], 1e-300)  # (F - p, count)
        g = jnp.pad(g, ((0, p), (0, 0)))
        gamma = jnp.where((shift == p)[None, :], g, gamma)
    return gamma / calib[None, :], psd


def improved_envelope_spectrum(coh: SpectralCoherence, band_hz=None):
    """Antoni's IES: the mean over the carrier pairs inside `band_hz` (both carriers;
    default every pair between 0 Hz and Nyquist, exclusive) of $|\\gamma(\\alpha, f)|$.
    Returns `(alpha_hz, ies)`."""
    f = np.asarray(coh.carrier_hz)
    lo, hi = (f[1], f[-2]) if band_hz is None else band_hz
    if not lo < hi:
        raise ValueError(f"band_hz must be (lo, hi) with lo < hi, got {band_hz!r}")
    dfc = f[1] - f[0]
    top = f[:, None] + np.asarray(coh.shift)[None, :] * dfc  # the other carrier, (F, A)
    inside = (f[:, None] >= lo - 1e-9) & (top <= hi + 1e-9)
    count = inside.sum(axis=0)
    if np.any(count == 0):
        raise ValueError(f"the band {lo:g}-{hi:g} Hz holds no pair of carriers {dfc:g} Hz "
                         f"apart reaching the cyclic frequency {float(coh.alpha_hz[-1]):g} "
                         "Hz: widen it or use a longer window")
    ies = jnp.sum(jnp.where(jnp.asarray(inside), jnp.abs(coh.coherence), 0.0), axis=0)
    return coh.alpha_hz, ies / jnp.asarray(count)
