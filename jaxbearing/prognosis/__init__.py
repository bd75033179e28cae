"""Stage 4, prognosis: simulated degradation, health-indicator criteria, the monotone map
and the physics-linked indicator, the Paris law, its Bayesian model (NUTS) and MH baseline,
RUL distributions and prognostic metrics.

May import from `dynamics` and `signal`."""

from .._checks import check_nuts_settings as check_nuts_settings
from ._degradation import (
    Degradation as Degradation,
    make_spall as make_spall,
    simulate_degradation as simulate_degradation,
    spall_angle as spall_angle,
)
from ._health import (
    baseline_distance as baseline_distance,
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
from ._mh import paris_mh as paris_mh, random_walk_metropolis as random_walk_metropolis
from ._monotone import MonotoneInterpolant as MonotoneInterpolant, isotonic as isotonic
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
from ._population import (
    Population as Population,
    fit_population as fit_population,
    population_model as population_model,
)
from ._rul import (
    alpha_lambda as alpha_lambda,
    percentiles as percentiles,
    phm2012_point_estimate as phm2012_point_estimate,
    phm2012_score as phm2012_score,
    relative_accuracy as relative_accuracy,
    rul_samples as rul_samples,
)
from ._two_stage import (
    Propagation as Propagation,
    TwoStagePosterior as TwoStagePosterior,
    TwoStagePrior as TwoStagePrior,
    latent_path as latent_path,
    run_two_stage as run_two_stage,
    shape_key as shape_key,
    two_stage_model as two_stage_model,
)
from ._two_stage_batch import (
    check_onset_cells as check_onset_cells,
    run_two_stage_batch as run_two_stage_batch,
)
