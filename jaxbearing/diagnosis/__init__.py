"""Stage 3a, diagnosis: envelope analysis that names the fault of a recording.

May import from `dynamics` and `signal`."""

from ._diagnose import (
    Diagnosis as Diagnosis,
    DiagnosisSettings as DiagnosisSettings,
    diagnose as diagnose,
    diagnose_batch as diagnose_batch,
)
from ._families import family_orders as family_orders
from ._metrics import frequency_accuracy as frequency_accuracy
from ._order_domain import (
    angle_from_profile as angle_from_profile,
    diagnose_order_domain as diagnose_order_domain,
)
from ._shaft_speed import (
    ShaftSpeedEstimate as ShaftSpeedEstimate,
    estimate_shaft_speed as estimate_shaft_speed,
    find_shaft_speed as find_shaft_speed,
)
