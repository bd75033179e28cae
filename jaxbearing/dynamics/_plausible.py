r"""Plausible ranges of the inputs of a simulation, and the warning for legal but suspicious
ones.

A value outside its range is not an error: the model integrates it. But the record is then
nothing a bearing on a test rig would give, and a user who typed `--rpm 1` for 1 kHz, or a
noise in g instead of m/s^2, should hear it. `simulate` calls `warn_implausible` before it
compiles (concrete inputs only; nothing is checked inside `jit`/`vmap`).

The ranges, and why:

- shaft speed 60-60 000 rpm: rigs and machines run 100-20 000 rpm; below 60 rpm a second
  holds less than one turn, above 60 000 rpm no deep-groove bearing survives (exactly 0,
  a bearing at rest as in statics, is not warned about);
- radial load 1 N - 100 kN: under 1 N no ball is loaded and the record is noise only;
  100 kN crushes a small bearing;
- sensor noise 0-100 m/s^2: an accelerometer's noise floor is mm/s^2 to 1 m/s^2; 10 g
  buries every impact;
- sampling rate above twice the resonance: the impacts ring at the resonator's mode;
  below its Nyquist rate the record holds no ringing and envelope analysis sees nothing.
"""

import math
import warnings

import numpy as np


class ImplausibleInputWarning(UserWarning):
    """A legal input outside the range where a real bearing (or the model) works."""


PLAUSIBLE = {  # name: (low, high, unit), as the user states it
    "shaft speed": (60.0, 60_000.0, "rpm"),
    "radial load": (1.0, 1e5, "N"),
    "sensor noise": (0.0, 100.0, "m/s^2"),
}


def outside(name, values, scale=1.0) -> str | None:
    """The message for `values` (times `scale`, into the unit of `PLAUSIBLE[name]`) outside
    the plausible range of `name`; None when all lie inside."""
    lo, hi, unit = PLAUSIBLE[name]
    arr = np.asarray(values, dtype=float).ravel() * scale
    arr = arr[np.isfinite(arr)]  # NaN is an invalid input, flagged per member elsewhere
    if arr.size == 0 or (np.all(arr >= lo) and np.all(arr <= hi)):
        return None
    bad = arr[(arr < lo) | (arr > hi)][0]
    return f"{name} {bad:g} {unit} is outside the plausible range {lo:g}-{hi:g} {unit}"


def implausible(model, operating, fs: float | None = None, noise_std=None, *,
                states_only: bool = False) -> list[str]:
    """One message per input of a simulation outside its plausible range (`PLAUSIBLE`);
    empty when all are plausible or not concrete. `states_only`: the caller reads the
    states (`SimulationConfig(save_states=True)`), so a rate below the resonance's Nyquist
    rate is no concern."""
    from .._checks import is_concrete

    notes = []
    speed, load = operating.speed_hz.values, operating.load_n.values
    turning = np.asarray(speed)[np.asarray(speed) != 0] if is_concrete(speed) else speed
    if is_concrete(speed) and (note := outside("shaft speed", turning, 60.0)):
        notes.append(note)
    # A load profile may start at 0 N (a run-up); only one that never loads is warned.
    peak_load = np.max(np.abs(np.asarray(load))) if is_concrete(load) else None
    if peak_load is not None and (note := outside("radial load", peak_load)):
        notes.append(note + ("; no ball is loaded and the record holds only noise"
                             if peak_load == 0 else
                             "; the balls are barely loaded and the shaft rattles in the "
                             "clearance" if peak_load < 1.0 else ""))
    if noise_std is not None and is_concrete(noise_std) and (
            note := outside("sensor noise", noise_std)):
        notes.append(note + " (10 g buries every impact)")
    p = model.params
    scalars = all(is_concrete(getattr(p, k)) and np.ndim(getattr(p, k)) == 0
                  for k in ("mp", "mr", "kp", "kr"))
    if fs is not None and not states_only and scalars:
        resonance = float(np.max(model.linear_modes_hz()["pedestal_resonator_y"][1]))
        if fs < 2 * resonance:
            notes.append(
                f"sampling rate {fs:g} Hz is below twice the model's resonance "
                f"({resonance:.0f} Hz; Nyquist {fs / 2:g} Hz): the record holds no impact "
                f"ringing, only the low-frequency response; for envelope analysis use fs >= "
                f"{math.ceil(2 * resonance):g} Hz, or move the resonance (kr, mr) below "
                f"{fs / 2:g} Hz")
    return notes


def warn_implausible(model, operating, fs=None, noise_std=None, *, states_only=False,
                     stacklevel: int = 3):
    """Emit one `ImplausibleInputWarning` per message of `implausible`."""
    for note in implausible(model, operating, fs, noise_std, states_only=states_only):
        warnings.warn(note, ImplausibleInputWarning, stacklevel=stacklevel)
