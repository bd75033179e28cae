"""Geometry presets for the bearings of the data sets (`method.md` section 1)."""

from ._geometry import BearingGeometry


_INCH = 0.0254

BEARINGS: dict[str, BearingGeometry] = {
    # SKF 6205-2RS JEM, CWRU drive end: 9 balls, Db = 0.3126 in, Dp = 1.537 in.
    "cwru-6205-de": BearingGeometry(
        9, 0.3126 * _INCH, 1.537 * _INCH, 0.0, name="cwru-6205-de"
    ),
    # SKF 6203-2RS JEM, CWRU fan end: 8 balls, Db = 0.2656 in, Dp = 1.122 in.
    "cwru-6203-fe": BearingGeometry(
        8, 0.2656 * _INCH, 1.122 * _INCH, 0.0, name="cwru-6203-fe"
    ),
    # Paderborn KAt test bearings, 6203: 8 balls, Db = 6.75 mm, Dp = 28.55 mm.
    "paderborn-6203": BearingGeometry(8, 6.75e-3, 28.55e-3, 0.0, name="paderborn-6203"),
    # FEMTO / PRONOSTIA: 13 balls, Db = 3.5 mm, Dp = 25.6 mm.
    "femto-pronostia": BearingGeometry(13, 3.5e-3, 25.6e-3, 0.0, name="femto-pronostia"),
}


def get_bearing(name: str) -> BearingGeometry:
    """The preset geometry called `name` (one of `BEARINGS`); `ValueError` otherwise."""
    try:
        return BEARINGS[name]
    except KeyError:
        known = ", ".join(sorted(BEARINGS))
        raise ValueError(f"unknown bearing {name!r}; known presets: {known}") from None
