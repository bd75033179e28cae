"""Stage 1, bearing dynamics: geometry and presets, physical parameters, operating
conditions, faults, smoothed switches, slip, the 5-DOF model and its vector field, its statics, the
solver and `simulate`.

Imports nothing from the other stages."""

from ._antialias import decimate as decimate
from ._faults import (
    AbstractFault as AbstractFault,
    BallFault as BallFault,
    InnerRaceFault as InnerRaceFault,
    OuterRaceFault as OuterRaceFault,
)
from ._geometry import BearingGeometry as BearingGeometry
from ._model import BearingModel as BearingModel
from ._operating import (
    OperatingConditions as OperatingConditions,
    PiecewiseLinear as PiecewiseLinear,
)
from ._parameters import (
    PARAMETER_NAMES as PARAMETER_NAMES,
    PARAMETER_UNITS as PARAMETER_UNITS,
    SEARCH_RANGES as SEARCH_RANGES,
    ModelParameters as ModelParameters,
)
from ._plausible import (
    PLAUSIBLE as PLAUSIBLE,
    ImplausibleInputWarning as ImplausibleInputWarning,
    implausible as implausible,
)
from ._presets import BEARINGS as BEARINGS, get_bearing as get_bearing
from ._signal import RESULTS as RESULTS, G as G, Signal as Signal
from ._simulate import (
    SimulationConfig as SimulationConfig,
    simulate as simulate,
    simulate_batch as simulate_batch,
)
from ._slip import SlipTable as SlipTable
from ._solver import UnrolledTsit5 as UnrolledTsit5
from ._statics import (
    bearing_deflection as bearing_deflection,
    static_equilibrium as static_equilibrium,
)
from ._support import SupportReference as SupportReference
from ._switches import Smoothing as Smoothing
from ._vector_field import VectorField as VectorField
