"""jaxbearing: differentiable physics of rolling element bearings in JAX."""

from ._cepstrum import prewhiten as prewhiten, real_cepstrum as real_cepstrum
from ._degradation import (
    Degradation as Degradation,
    make_spall as make_spall,
    simulate_degradation as simulate_degradation,
    spall_angle as spall_angle,
)
from ._diagnose import (
    Diagnosis as Diagnosis,
    DiagnosisSettings as DiagnosisSettings,
    diagnose as diagnose,
    diagnose_batch as diagnose_batch,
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
from ._faults import (
    AbstractFault as AbstractFault,
    BallFault as BallFault,
    InnerRaceFault as InnerRaceFault,
    OuterRaceFault as OuterRaceFault,
)
from ._features import (
    crest_factor as crest_factor,
    kurtosis as kurtosis,
    peak_to_peak as peak_to_peak,
    rms as rms,
    skewness as skewness,
    time_features as time_features,
)
from ._filters import band_gain as band_gain, bandpass as bandpass, decimate as decimate
from ._geometry import BearingGeometry as BearingGeometry
from ._health import (
    block_average as block_average,
    monotonicity as monotonicity,
    moving_average as moving_average,
    normalise_to_healthy as normalise_to_healthy,
    prognosability as prognosability,
    rank_indicators as rank_indicators,
    ranking_table as ranking_table,
    robustness as robustness,
    shifted_to_one as shifted_to_one,
    trendability as trendability,
)
from ._identify import (
    IdentificationProblem as IdentificationProblem,
    IdentificationResult as IdentificationResult,
    identify as identify,
    make_problem as make_problem,
    refine as refine,
)
from ._kurtogram import Kurtogram as Kurtogram, kurtogram as kurtogram
from ._loaders._recording import Recording as Recording
from ._loaders.auto import load_recording as load_recording
from ._loaders.cwru import load_cwru as load_cwru, parse_cwru_name as parse_cwru_name
from ._loaders.download import fetch_cwru as fetch_cwru
from ._loaders.femto import (
    FEMTO_FS as FEMTO_FS,
    FEMTO_LEARNING as FEMTO_LEARNING,
    FEMTO_TEST_RUL_S as FEMTO_TEST_RUL_S,
    femto_split as femto_split,
    load_femto_features as load_femto_features,
    load_femto_snapshot as load_femto_snapshot,
)
from ._loaders.ims import load_ims_features as load_ims_features
from ._loaders.ottawa import load_ottawa as load_ottawa
from ._loaders.paderborn import load_paderborn as load_paderborn
from ._loss import (
    FeatureTarget as FeatureTarget,
    feature_loss as feature_loss,
    signal_features as signal_features,
    spectral_loss as spectral_loss,
    welch_log_psd as welch_log_psd,
)
from ._metrics import frequency_accuracy as frequency_accuracy
from ._mh import paris_mh as paris_mh, random_walk_metropolis as random_walk_metropolis
from ._model import BearingModel as BearingModel
from ._monotone import MonotoneInterpolant as MonotoneInterpolant, isotonic as isotonic
from ._operating import (
    OperatingConditions as OperatingConditions,
    PiecewiseLinear as PiecewiseLinear,
)
from ._order import (
    angle_from_speed as angle_from_speed,
    angle_from_tacho as angle_from_tacho,
    angular_resample as angular_resample,
    order_spectrum as order_spectrum,
)
from ._parameters import (
    PARAMETER_NAMES as PARAMETER_NAMES,
    PARAMETER_UNITS as PARAMETER_UNITS,
    SEARCH_RANGES as SEARCH_RANGES,
    ModelParameters as ModelParameters,
)
from ._paris import (
    fit_paris as fit_paris,
    paris_crack as paris_crack,
    paris_cycles_to as paris_cycles_to,
    paris_integrate as paris_integrate,
)
from ._paris_bayes import (
    ParisPriors as ParisPriors,
    Posterior as Posterior,
    paris_model as paris_model,
    run_nuts as run_nuts,
    validate_measurements as validate_measurements,
)
from ._physics_hi import PhysicsLinkedIndicator as PhysicsLinkedIndicator
from ._presets import BEARINGS as BEARINGS, get_bearing as get_bearing
from ._pso import ParticleSwarm as ParticleSwarm, SwarmSolution as SwarmSolution, run_pso as run_pso
from ._rul import (
    alpha_lambda as alpha_lambda,
    percentiles as percentiles,
    phm2012_point_estimate as phm2012_point_estimate,
    phm2012_score as phm2012_score,
    relative_accuracy as relative_accuracy,
    rul_samples as rul_samples,
)
from ._signal import G as G, Signal as Signal
from ._simulate import SimulationConfig as SimulationConfig, simulate as simulate
from ._slip import SlipTable as SlipTable
from ._statics import static_equilibrium as static_equilibrium
from ._switches import Smoothing as Smoothing


__version__ = "0.1.0"
