"""Stage 3b, identification: the particle swarm, the losses, the identification problem and
its gradient refinement.

May import from `dynamics` and `signal`."""

from ._identify import (
    IdentificationProblem as IdentificationProblem,
    IdentificationResult as IdentificationResult,
    identify as identify,
    make_problem as make_problem,
    refine as refine,
)
from ._loss import (
    FeatureTarget as FeatureTarget,
    feature_loss as feature_loss,
    signal_features as signal_features,
    spectral_loss as spectral_loss,
    welch_log_psd as welch_log_psd,
)
from ._pso import ParticleSwarm as ParticleSwarm, SwarmSolution as SwarmSolution, run_pso as run_pso
