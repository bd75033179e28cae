"""Real cepstrum and cepstrum pre-whitening (Randall & Sawalhi 2011)."""

import jax.numpy as jnp
from jaxtyping import Array, Float


def real_cepstrum(x: Float[Array, "... n"]) -> Float[Array, "... n"]:
    """$\\mathcal{F}^{-1}\\{\\ln |X|\\}$ of `x`."""
    spectrum = jnp.fft.fft(x, axis=-1)
    return jnp.real(jnp.fft.ifft(jnp.log(jnp.abs(spectrum) + 1e-300), axis=-1))


def prewhiten(x: Float[Array, "... n"]) -> Float[Array, "... n"]:
    """Cepstrum pre-whitening: $\\mathcal{F}^{-1}\\{X / |X|\\}$, the signal with its real
    cepstrum set to zero except at zero quefrency. Removes discrete components (shaft
    harmonics, electrical tones) and the transfer path; impulses remain impulses."""
    x = x - jnp.mean(x, axis=-1, keepdims=True)
    spectrum = jnp.fft.fft(x, axis=-1)
    mag = jnp.abs(spectrum)
    floor = 1e-12 * jnp.max(mag, axis=-1, keepdims=True)
    white = (spectrum / jnp.maximum(mag, floor)).at[..., 0].set(0.0)  # the mean stays 0
    return jnp.real(jnp.fft.ifft(white, axis=-1))
