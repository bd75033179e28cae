"""Stage 3a, diagnosis: envelope analysis that names the fault of a recording.

May import from `dynamics` and `signal`."""

from ._diagnose import (
    Diagnosis as Diagnosis,
    DiagnosisSettings as DiagnosisSettings,
    diagnose as diagnose,
    diagnose_batch as diagnose_batch,
)
from ._metrics import frequency_accuracy as frequency_accuracy
