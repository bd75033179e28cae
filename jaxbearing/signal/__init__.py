"""Stage 2, signal processing: filters, envelope and squared envelope spectra, kurtogram,
cepstrum pre-whitening, discrete/random separation, the cyclic spectral coherence and
improved envelope spectrum, minimum entropy deconvolution, time-domain features, order
tracking.

May import from `dynamics` only (it re-exports the simulator's anti-alias `decimate`)."""

from ..dynamics._antialias import decimate as decimate
from ._cepstrum import prewhiten as prewhiten, real_cepstrum as real_cepstrum
from ._cyclic import (
    SpectralCoherence as SpectralCoherence,
    improved_envelope_spectrum as improved_envelope_spectrum,
    spectral_coherence as spectral_coherence,
)
from ._envelope import (
    amplitude_at as amplitude_at,
    analytic_signal as analytic_signal,
    envelope as envelope,
    envelope_spectrum as envelope_spectrum,
    peak_in_band as peak_in_band,
    peak_near as peak_near,
    squared_envelope_spectrum as squared_envelope_spectrum,
)
from ._features import (
    crest_factor as crest_factor,
    kurtosis as kurtosis,
    peak_to_peak as peak_to_peak,
    rms as rms,
    skewness as skewness,
    time_features as time_features,
)
from ._filters import band_gain as band_gain, bandpass as bandpass
from ._kurtogram import Kurtogram as Kurtogram, kurtogram as kurtogram
from ._med import med_filter as med_filter
from ._order import (
    angle_from_speed as angle_from_speed,
    angle_from_tacho as angle_from_tacho,
    angular_resample as angular_resample,
    order_spectrum as order_spectrum,
)
from ._separation import discrete_random_separation as discrete_random_separation
