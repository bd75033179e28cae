"""Stage 3b, identification: the particle swarm, the losses, the identification problem, its
gradient refinement and its identifiability (Gauss-Newton information).

May import from `dynamics` and `signal`."""

from ._identify import (
    IdentificationProblem as IdentificationProblem,
    IdentificationResult as IdentificationResult,
    damping_ratio as damping_ratio,
    identify as identify,
    make_problem as make_problem,
    refine as refine,
    resonance_hz as resonance_hz,
    uncertainty as uncertainty,
)
from ._loss import (
    FeatureTarget as FeatureTarget,
    feature_loss as feature_loss,
    loss_residuals as loss_residuals,
    signal_features as signal_features,
    spectral_loss as spectral_loss,
    welch_log_psd as welch_log_psd,
)
from ._pso import ParticleSwarm as ParticleSwarm, SwarmSolution as SwarmSolution, run_pso as run_pso
from ._uncertainty import (
    Uncertainty as Uncertainty,
    gauss_newton_uncertainty as gauss_newton_uncertainty,
)
