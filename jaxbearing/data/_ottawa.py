"""University of Ottawa bearing data under time-varying speed (Huang & Baddour 2018).

Each `.mat` holds `Channel_1` (accelerometer) and `Channel_2` (the encoder's pulse train,
1024 pulses per revolution), sampled at 200 kHz for 10 s. Speed varies, so there is no
single rpm: use `angle_from_tacho(t, extra["tacho"], 1024)` and order tracking.
"""

import pathlib

from ._recording import Recording, as_signal, read_mat


FS = 200_000.0
PULSES_PER_REV = 1024


def load_ottawa(path) -> Recording:
    """Load the accelerometer and encoder of one Ottawa variable-speed record."""
    path = pathlib.Path(path)
    data = read_mat(path)
    for key in ("Channel_1", "Channel_2"):
        if key not in data:
            keys = sorted(k for k in data if not k.startswith("__"))
            raise ValueError(f"{path.name}: missing {key} (keys: {keys}); not the Ottawa "
                             "layout")
    accel = as_signal(data["Channel_1"], f"{path.name}:Channel_1")
    tacho = as_signal(data["Channel_2"], f"{path.name}:Channel_2")
    if tacho.shape != accel.shape:
        raise ValueError(f"{path.name}: Channel_1 and Channel_2 differ in length")
    return Recording(accel, FS, None, "Channel_1", "g", None, None, str(path),
                     {"tacho": tacho, "pulses_per_rev": PULSES_PER_REV})
