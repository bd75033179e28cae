r"""Objectives for identification: the thesis's feature matching and a richer, smooth
spectral distance.

- `feature_loss` (`method.md` section 3): mean squared error between measured and
  simulated features, each normalised so the error means something. RMS, kurtosis and
  the squared-envelope-spectrum peak amplitude near the fault frequency are relative
  errors. The peak frequency error is divided by the slip tolerance times the target, or
  by one frequency bin of the simulation where that is coarser.
- `spectral_loss`: the mean squared difference of log10 Welch power spectra over a band
  (the resonances and the impact energy), plus `feature_loss` without the peak frequency,
  whose argmax has no gradient. It is differentiable through `simulate`, and it is **the
  one objective** of identification: the swarm and the gradient refinement both minimise
  it. It is the sum of squares of `loss_residuals`, whose Jacobian gives the Gauss-Newton
  (Fisher) information (`_uncertainty.py`).

The thesis's swarm minimised `feature_loss`. Four numbers (RMS, kurtosis, one envelope
line and its frequency) do not say where the resonance is: on a record simulated with the
resonance at 11.25 kHz the swarm on `feature_loss` returned 8.51 kHz, since the wrong
resonance matches the four numbers as well. The spectrum pins it; `feature_loss` is still
reported beside it.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..signal._envelope import envelope_spectrum
from ..signal._features import kurtosis, rms


def welch_log_psd(x: Float[Array, " n"], nperseg: int) -> Float[Array, " m"]:
    """log10 of the Welch average periodogram (Hann, 50 % overlap), arbitrary scale."""
    n = x.shape[-1]
    step = nperseg // 2
    count = (n - nperseg) // step + 1
    if count < 1:
        raise ValueError(f"signal of {n} samples is shorter than nperseg = {nperseg}")
    idx = np.arange(count)[:, None] * step + np.arange(nperseg)[None, :]
    window = jnp.asarray(np.hanning(nperseg))
    seg = x[idx] - jnp.mean(x[idx], axis=-1, keepdims=True)
    power = jnp.mean(jnp.abs(jnp.fft.rfft(seg * window, axis=-1)) ** 2, axis=0)
    return jnp.log10(power + 1e-30)


def signal_features(x, fs: float, band, target_hz, tol: float) -> Float[Array, "4"]:
    """`[rms, kurtosis, SES peak amplitude, SES peak frequency]` of `x`; the peak is the
    largest line within `tol * target_hz` of `target_hz` in the squared envelope spectrum
    of `band`."""
    f, ses = envelope_spectrum(x, fs, band, squared=True)
    f = jnp.asarray(f)
    near = jnp.abs(f - target_hz) <= jnp.maximum(tol * target_hz, 1.5 * (f[1] - f[0]))
    k = jnp.argmax(jnp.where(near, ses, -jnp.inf))
    return jnp.stack([rms(x), kurtosis(x), ses[k], f[k]])


def spectral_moments(log_psd, fs: float, nperseg: int, mask) -> Float[Array, "2"]:
    """`[centroid, spread]` (Hz) of the power spectrum `10**log_psd` over the bins `mask`:
    where the vibration energy sits, and how wide. Unlike the log-PSD difference, whose
    landscape is flat once the simulated and measured resonances no longer overlap, the
    centroid moves with the resonance across the whole search range, so the swarm is
    drawn toward it from afar."""
    f = jnp.asarray(np.fft.rfftfreq(nperseg, 1.0 / fs)[np.asarray(mask)])
    power = 10.0 ** log_psd[jnp.asarray(np.asarray(mask))]
    w = power / jnp.sum(power)
    centroid = jnp.sum(w * f)
    spread = jnp.sqrt(jnp.sum(w * (f - centroid) ** 2))
    return jnp.stack([centroid, spread])


class FeatureTarget(eqx.Module):
    """The measured side of the objectives.

    **Fields:** `features` (see `signal_features`), `log_psd` (Welch, `nperseg`), the
    envelope `band` and spectral `mask` (static), `target_hz`, `tol`, `fs`, `nperseg`.
    """

    features: Float[Array, "4"]
    log_psd: Float[Array, " m"]
    moments: Float[Array, "2"]
    target_hz: Float[Array, ""]
    band: tuple = eqx.field(static=True)
    mask: tuple = eqx.field(static=True)
    fs: float = eqx.field(static=True)
    tol: float = eqx.field(static=True)
    nperseg: int = eqx.field(static=True)

    @classmethod
    def from_signal(cls, x, fs: float, band, target_hz: float, *, tol: float = 0.01,
                    nperseg: int = 1024, psd_band=None, segment: int | None = None):
        """Features and spectrum of the measured signal `x` (unit: as the simulation's,
        g for the data sets). `psd_band` (Hz) defaults to (200 Hz, 0.45 fs).

        `segment`: the simulated record's length in samples. RMS, kurtosis and the
        envelope line are then the means over the measured record's non-overlapping
        segments of that length, so that both sides are measured alike: an envelope
        line's peak depends on the spectrum's resolution (slip spreads it, the bins
        scallop it), kurtosis on the record's length. The Welch spectrum uses the whole
        record (more segments, the same expectation)."""
        x = jnp.asarray(x, dtype=float)
        lo, hi = psd_band or (200.0, 0.45 * fs)
        if psd_band is not None and not (0 <= lo < hi <= fs / 2):
            raise ValueError(f"psd_band must satisfy 0 <= low < high <= fs/2 = {fs / 2:g} "
                             f"Hz, got {psd_band}")
        f = np.fft.rfftfreq(nperseg, 1 / fs)
        mask = tuple(np.nonzero((f >= lo) & (f <= hi))[0].tolist())
        band = (float(band[0]), float(band[1]))
        log_psd = welch_log_psd(x, nperseg)
        if segment is not None and x.shape[-1] >= 2 * segment:
            count = x.shape[-1] // segment
            pieces = x[: count * segment].reshape(count, segment)
            features = jnp.mean(jax.vmap(
                lambda piece: signal_features(piece, fs, band, target_hz, tol))(pieces),
                axis=0)
        else:
            features = signal_features(x, fs, band, target_hz, tol)
        return cls(features, log_psd,
                   spectral_moments(log_psd, fs, nperseg, mask),
                   jnp.asarray(float(target_hz)), band, mask, float(fs), tol, nperseg)


def _relative(sim, target, k):
    return (sim[k] - target.features[k]) / jnp.abs(target.features[k])


def feature_loss(x_sim, target: FeatureTarget) -> Float[Array, ""]:
    """The thesis's objective: mean squared normalised feature error. The peak frequency
    error is in units of the larger of the slip tolerance and one bin of the simulated
    spectrum (a short simulation cannot resolve finer)."""
    sim = signal_features(x_sim, target.fs, target.band, target.target_hz, target.tol)
    resolution = target.fs / x_sim.shape[-1]
    freq = (sim[3] - target.features[3]) / jnp.maximum(target.tol * target.target_hz,
                                                        resolution)
    return jnp.mean(jnp.stack([_relative(sim, target, 0), _relative(sim, target, 1),
                               _relative(sim, target, 2), freq]) ** 2)


# The last residuals: relative errors of RMS, kurtosis, the envelope-line amplitude, the
# spectral centroid and the spectral spread.
N_FEATURE_RESIDUALS = 5


def loss_residuals(x_sim, target: FeatureTarget) -> Float[Array, " m"]:
    """The residuals whose sum of squares is `spectral_loss`: the log10-PSD differences
    over the mask less their mean (the shape of the spectrum, whatever its level, so that
    the resonance is found whatever the amplitude parameters), divided by the square root
    of their number, then the relative errors
    of RMS, kurtosis, the envelope-line amplitude, the spectral centroid and the spectral
    spread (`spectral_moments`), divided by the square root of 5."""
    mask = jnp.asarray(np.asarray(target.mask))
    log_psd = welch_log_psd(x_sim, target.nperseg)
    diff = log_psd[mask] - target.log_psd[mask]
    diff = diff - jnp.mean(diff)  # the spectrum's shape; its level is the RMS residual's
    sim = signal_features(x_sim, target.fs, target.band, target.target_hz, target.tol)
    moments = spectral_moments(log_psd, target.fs, target.nperseg, target.mask)
    smooth = jnp.concatenate([jnp.stack([_relative(sim, target, k) for k in range(3)]),
                              moments / target.moments - 1.0])
    return jnp.concatenate([diff / np.sqrt(diff.shape[0]),
                            smooth / np.sqrt(N_FEATURE_RESIDUALS)])


def spectral_loss(x_sim, target: FeatureTarget) -> Float[Array, ""]:
    """The objective of identification: mean squared log10-PSD difference over the mask
    (less its mean),
    plus the mean squared relative error of RMS, kurtosis, the envelope-line amplitude
    (the smooth part of `feature_loss`), the spectral centroid and spread. Equal to
    `sum(loss_residuals(...)**2)`."""
    return jnp.sum(loss_residuals(x_sim, target) ** 2)
