"""Diagnosis beyond the records its settings were chosen on: the outer-race faults at 3:00
and 12:00 (never used to choose anything), and every record under a 2 % rpm error."""

import jax
import numpy as np
import pytest
from helpers import CWRU

import jaxbearing as jb


def _cwru_12k(data_dir, n=120_000):
    """Every CWRU record at 12 kHz (the 48 kHz normal baseline decimated by 4), cut to n."""
    out = []
    for path in sorted((data_dir / "cwru").glob("*/*.mat")):
        rec = jb.load_cwru(path)
        x = rec.signal
        if rec.fs == 48_000.0:
            x = np.asarray(jb.decimate(jax.numpy.asarray(x), 4))
        out.append((path.name, rec, x[:n]))
    assert len(out) >= 41
    return out


def test_off_load_zone_outer_race_records_are_named_right(data_dir):
    # The 3:00 and 12:00 records never entered a choice of settings (MANIFEST: weak
    # impacts opposite the load zone).
    for name, rec, x in _cwru_12k(data_dir):
        if rec.extra.get("position") in ("3:00", "12:00"):
            res = jb.diagnose(x, 12_000.0, rec.shaft_hz, CWRU)
            assert res.fault == "outer_race", name
            assert res.p_values["outer_race"] < 1e-6, name


@pytest.mark.parametrize("records", [
    "1 hp",  # one record of every fault kind, size and position (and the normal one)
    pytest.param("all", marks=pytest.mark.slow),  # all 41: 4 min here on 2 cores
])
def test_verdicts_survive_a_two_percent_rpm_error(data_dir, records):
    # The records (their first 5 s), the speed scaled by 0.98 and 1.02: the verdict stays (the
    # comb's speed search spans +-3 %), and the named line stays where it was found.
    # The 2 % are on top of the true speed. Where the shaft's own harmonics put the speed
    # more than 1 % from the file's (jb.estimate_shaft_speed, independent of the fault
    # combs; OR007@12_1 only: its lines sit 1.7 % above theory at the file's rpm,
    # MANIFEST), the true speed is the estimate; otherwise it is the file's rpm, with the
    # lines' own -0.3..+0.5 % offsets left in.
    # experiments/cwru_diagnosis.py does the same on 10 s with 0.99 and 1.01 too.
    anchored = []
    for name, rec, x in _cwru_12k(data_dir, 60_000):
        if records == "1 hp" and rec.extra["load_hp"] != 1 and rec.label != "normal":
            continue
        base = jb.diagnose(x, 12_000.0, rec.shaft_hz, CWRU)
        est = jb.estimate_shaft_speed(x, 12_000.0, rec.shaft_hz)
        true_hz = rec.shaft_hz
        if est.reliable and abs(est.shaft_hz / rec.shaft_hz - 1) > 0.01:
            true_hz = est.shaft_hz
            anchored.append(name)
        for factor in (0.98, 1.02):
            given_hz = true_hz * factor
            res = jb.diagnose(x, 12_000.0, given_hz, CWRU)
            assert res.fault == base.fault, (name, factor)
            if base.fault in ("outer_race", "inner_race"):
                # Race lines: where they were found, to 2 bins. (Ball combs, 2 BSF with
                # FTF sidebands, can settle on another of their near-equal maxima.)
                df = 12_000.0 / x.size
                assert res.fault_frequency_hz == pytest.approx(base.fault_frequency_hz,
                                                               abs=2 * df), (name, factor)
                # The same speed found from either start: given x factor, to 0.2 %.
                assert res.speed_scale * given_hz == pytest.approx(
                    base.speed_scale * rec.shaft_hz, rel=2e-3), (name, factor)
    assert anchored == ["12k_Drive_End_OR007@12_1_158.mat"]
