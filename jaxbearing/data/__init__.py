"""Loaders of real recordings (CWRU, Paderborn, FEMTO/PRONOSTIA, IMS, Ottawa) and the
CWRU download.

Imports nothing from the other stages: a `Recording` is plain NumPy."""

from ._auto import load_recording as load_recording
from ._cwru import load_cwru as load_cwru, parse_cwru_name as parse_cwru_name
from ._download import fetch_cwru as fetch_cwru, fetch_cwru_set as fetch_cwru_set
from ._examples import (
    EXAMPLES as EXAMPLES,
    example_path as example_path,
    example_recording as example_recording,
)
from ._femto import (
    FEMTO_FS as FEMTO_FS,
    FEMTO_LEARNING as FEMTO_LEARNING,
    FEMTO_TEST_RUL_S as FEMTO_TEST_RUL_S,
    femto_split as femto_split,
    load_femto_features as load_femto_features,
    load_femto_snapshot as load_femto_snapshot,
)
from ._ims import load_ims_features as load_ims_features
from ._ottawa import load_ottawa as load_ottawa
from ._paderborn import load_paderborn as load_paderborn
from ._recording import Recording as Recording
