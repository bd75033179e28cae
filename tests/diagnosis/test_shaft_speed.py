"""The shaft speed from the record's spectrum: exact harmonics, noise, the CWRU records
(the files' rpm and the MANIFEST's offsets as the truth), and the command line's use of
it for files that state no speed."""

import json

import numpy as np
import pytest
import scipy.io

import jaxbearing as jb
from jaxbearing.cli import main


FS = 12_000.0


def _harmonics(f0, seconds=5.0, noise=1.0, seed=0):
    t = np.arange(int(seconds * FS)) / FS
    rng = np.random.default_rng(seed)
    x = sum(0.1 * np.cos(2 * np.pi * k * f0 * t + rng.uniform(0, 2 * np.pi))
            for k in range(1, 11))
    return x + noise * rng.normal(size=t.size)


def test_exact_harmonics_in_noise_are_found_to_the_resolution():
    # 10 harmonics of 29.37 Hz, amplitude 0.1 each, in unit white noise (each line
    # ~19 dB over its bin's noise at 5 s), guessed 6 % low: the estimate is within the
    # 10th harmonic's resolution, df / 10 = 0.02 Hz (0.07 %).
    f0 = 29.37
    est = jb.estimate_shaft_speed(_harmonics(f0), FS, f0 * 0.94)
    assert est.shaft_hz == pytest.approx(f0, rel=7e-4)
    assert est.harmonics_found == tuple(range(1, 11)) and est.reliable


def test_noise_alone_finds_no_harmonics():
    # Under the null each harmonic's u is about Exp(1); at the best of ~2000 candidates
    # its ten values are the largest of many, yet rarely above 10 (p ~ 4.5e-5 each).
    found = [jb.estimate_shaft_speed(np.random.default_rng(s).normal(size=60_000), FS,
                                     29.95).harmonics_found for s in range(10)]
    assert max(len(f) for f in found) <= 1, found
    assert not any(jb.estimate_shaft_speed(np.random.default_rng(s).normal(size=60_000),
                                           FS, 29.95).reliable for s in range(3))


def test_lines_that_are_not_the_shaft_are_not_reliable():
    # Even harmonics only (mains harmonics at 60, 120, 180 Hz near a 29.5 Hz shaft guess,
    # and nothing at the shaft itself): the best speed is 30 Hz, whose harmonics 2, 4, 6
    # carry the lines; "found" but not reliable, since every found number is even.
    t = np.arange(60_000) / FS
    x = sum(0.1 * np.cos(2 * np.pi * 60.0 * m * t) for m in range(1, 6))
    x = x + np.random.default_rng(0).normal(size=t.size)
    est = jb.estimate_shaft_speed(x, FS, 29.5)
    assert est.shaft_hz == pytest.approx(30.0, rel=1e-3)
    assert est.harmonics_found == (2, 4, 6, 8, 10) and not est.reliable
    # With the shaft's own odd harmonics present it is reliable again.
    x = x + sum(0.1 * np.cos(2 * np.pi * 30.0 * k * t) for k in (1, 3, 5))
    assert jb.estimate_shaft_speed(x, FS, 29.5).reliable


def test_a_speed_outside_the_search_is_flagged_at_its_edge():
    # The truth 0.3 % above the search's top (29 x 1.1): the first harmonics' main lobes
    # pull the estimate to the edge, which is flagged, and the estimate is not reliable.
    est = jb.estimate_shaft_speed(_harmonics(29.0 * 1.1 * 1.003), FS, 29.0)
    assert est.at_search_edge and not est.reliable
    assert est.shaft_hz == pytest.approx(29.0 * 1.1, abs=FS / 60_000)  # within a bin


def test_cwru_records_speed_from_their_nominal_load_speed(data_dir):
    # 5 s of every CWRU record, guessed at the nominal speed of its load (CWRU's table):
    # the estimate lies within 0.2 % of the file's rpm (measured: at most 0.15 %), except
    # OR007@12_1, whose BPFO comb sits 1.72 % above theory at the file's rpm where the
    # other records' sit 0.16-0.47 % above (slip): its shaft is therefore 1.25-1.56 %
    # faster than the file says, and the estimate must say so (1.0-2.0 %).
    off = {}
    for path in sorted((data_dir / "cwru").glob("*/*.mat")):
        rec = jb.load_cwru(path)
        x = np.asarray(rec.signal[: int(5 * rec.fs)])
        est = jb.estimate_shaft_speed(x, rec.fs, rec.extra["nominal_rpm"] / 60.0)
        assert est.reliable, path.name
        off[path.name] = 100 * (est.shaft_hz / rec.shaft_hz - 1)
    assert len(off) >= 41
    odd = off.pop("12k_Drive_End_OR007@12_1_158.mat")
    assert 1.0 < odd < 2.0, odd
    worst = max(off, key=lambda k: abs(off[k]))
    assert abs(off[worst]) < 0.2, (worst, off[worst])


def test_bad_arguments_are_named():
    x = _harmonics(29.0)
    with pytest.raises(ValueError, match="search must be in"):
        jb.estimate_shaft_speed(x, FS, 29.0, search=0.5)
    with pytest.raises(ValueError, match="at least 20 are needed"):
        jb.estimate_shaft_speed(x[:2000], FS, 29.0)
    with pytest.raises(ValueError, match="above fs/2"):
        jb.estimate_shaft_speed(x, FS, 700.0)
    with pytest.raises(ValueError, match="guess_hz must be a positive"):
        jb.estimate_shaft_speed(x, FS, float("nan"))


def test_cli_estimates_the_speed_of_a_file_that_states_none(data_dir, tmp_path, capsys):
    # A real inner-race record saved without its X###RPM entry: the command estimates the
    # speed near the nominal 1772 rpm of its 1 hp load, says so, and diagnoses at it.
    rec = jb.load_cwru(data_dir / "cwru" / "12k_drive_end" / "12k_Drive_End_IR007_1_106.mat")
    path = tmp_path / "12k_Drive_End_IR007_1_106.mat"
    scipy.io.savemat(path, {"X106_DE_time": np.asarray(rec.signal[:60_000])[:, None]})
    assert main(["diagnose", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["rpm_source"] == "signal" and out["fault"] == "inner_race"
    assert out["rpm"] == pytest.approx(rec.rpm, rel=1e-3)
    assert "states no shaft speed" in captured.err and "nominal 1772 rpm" in captured.err
    # Noise under the same name: no shaft harmonics, so the speed must be given.
    scipy.io.savemat(path, {"X106_DE_time": np.random.default_rng(0).normal(size=(60_000, 1))})
    assert main(["diagnose", str(path), "--json"]) == 2
    err = capsys.readouterr().err
    assert "no clear shaft harmonics" in err and "pass --rpm" in err


def test_cli_warns_when_the_stated_speed_contradicts_the_harmonics(data_dir, capsys):
    path = data_dir / "cwru" / "12k_drive_end" / "12k_Drive_End_IR007_1_106.mat"
    rpm = jb.load_cwru(path).rpm
    assert main(["diagnose", str(path), "--json", "--rpm", f"{rpm * 1.015:.1f}"]) == 0
    captured = capsys.readouterr()
    assert "shaft harmonics put the speed at" in captured.err and "-1.4" in captured.err
    assert f"differs from the {rpm:g} rpm the file states, by +1.5 %" in captured.err
    out = json.loads(captured.out)
    assert out["rpm_source"] == "option"
    assert out["rpm_estimate"] == pytest.approx(rpm, rel=1e-3)
    assert main(["diagnose", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    assert "shaft harmonics" not in captured.err
    assert json.loads(captured.out)["rpm_source"] == "file"
    # Twice the speed: every harmonic of 2 fr is a shaft harmonic too, so only the file's
    # own rpm can object.
    assert main(["diagnose", str(path), "--json", "--rpm", f"{2 * rpm:g}"]) == 0
    assert "differs from the" in capsys.readouterr().err


# Without a guess (`find_shaft_speed`).


def _series(f0, amplitudes, seconds=10.0, seed=0):
    t = np.arange(int(seconds * FS)) / FS
    rng = np.random.default_rng(seed)
    x = sum(a * np.cos(2 * np.pi * k * f0 * t + rng.uniform(0, 2 * np.pi))
            for k, a in enumerate(amplitudes, start=1))
    return x + rng.normal(size=t.size)


def test_without_a_guess_exact_harmonics_are_found_over_the_whole_range():
    # 10 harmonics of 41.3 Hz in unit noise, searched over the default 5-100 Hz: within
    # the 10th harmonic's resolution (df / 10 = 0.01 Hz at 10 s), no sub-multiple taken.
    est = jb.find_shaft_speed(_series(41.3, [0.1] * 10), FS)
    assert est.shaft_hz == pytest.approx(41.3, abs=0.01)
    assert est.reliable and est.submultiple == 1 and est.range_hz == (5.0, 100.0)


def test_without_a_guess_strong_even_harmonics_do_not_double_the_speed():
    # Even harmonics of 23.7 Hz strong (u ~ 1800 at 10 s), odd ones weak (u ~ 50): the
    # capped sum over 10 harmonics is higher at 47.4 Hz (ten strong lines) than at 23.7 Hz
    # (five strong, five weak), so the half must be taken from its own odd harmonics.
    amplitudes = [0.3 if k % 2 == 0 else 0.05 for k in range(1, 21)]
    est = jb.find_shaft_speed(_series(23.7, amplitudes), FS)
    assert est.submultiple == 2 and est.reliable
    assert est.shaft_hz == pytest.approx(23.7, abs=0.01)
    # Without the odd harmonics the series is that of 47.4 Hz, and so is the answer.
    est = jb.find_shaft_speed(_series(23.7, [0.3 if k % 2 == 0 else 0.0
                                             for k in range(1, 21)]), FS)
    assert est.submultiple == 1 and est.shaft_hz == pytest.approx(47.4, abs=0.02)


def test_without_a_guess_noise_is_not_reliable():
    for seed in range(3):
        est = jb.find_shaft_speed(np.random.default_rng(seed).normal(size=120_000), FS)
        assert not est.reliable, (seed, est.harmonics_found)


def test_without_a_guess_cwru_fan_end_sensor_gives_the_shaft_not_twice(data_dir):
    # OR007@3_0's fan-end channel: the capped sum's best candidate is twice the speed
    # (harmonics 2-20 of the shaft are there, so the comb of 2 fr is full), and the half's
    # own (odd) harmonics bring it back to within 0.5 % of the file's rpm.
    rec = jb.load_cwru(data_dir / "cwru" / "12k_drive_end_or_3_12"
                       / "12k_Drive_End_OR007@3_0_144.mat", channel="FE")
    est = jb.find_shaft_speed(np.asarray(rec.signal[: int(10 * rec.fs)]), rec.fs)
    assert est.reliable and est.submultiple == 2
    assert est.shaft_hz == pytest.approx(rec.shaft_hz, rel=5e-3)


def test_without_a_guess_bad_arguments_are_named():
    x = _series(29.0, [0.1] * 10, seconds=5.0)
    with pytest.raises(ValueError, match="needs at least 8 s"):
        jb.find_shaft_speed(x, FS)
    with pytest.raises(ValueError, match="0 < low < high"):
        jb.find_shaft_speed(x, FS, (60.0, 30.0), min_seconds=0)
    with pytest.raises(ValueError, match="lower the range"):
        jb.find_shaft_speed(x, FS, (10.0, 700.0), min_seconds=0)
    with pytest.raises(ValueError, match="at least 20 are needed"):
        jb.find_shaft_speed(x[:6000], FS, (10.0, 50.0), min_seconds=0)
    with pytest.raises(ValueError, match="no speed range to search"):
        jb.find_shaft_speed(x[:400], 2000.0, min_seconds=0)  # 0.2 s: 20 turns: 6000 rpm
    with pytest.raises(ValueError, match="NaN"):
        jb.find_shaft_speed(np.where(np.arange(x.size) == 5, np.nan, x), FS, min_seconds=0)


def test_without_a_guess_the_refinement_does_not_drift_onto_a_nearby_line():
    # A 59.12 Hz series (harmonics 2-10 of 29.56 Hz: the data cannot tell them apart) with
    # a strong mains line at 60 Hz, 1.5 % away, searched in 50-66.7 Hz: the series, not
    # the one line, gives the speed.
    t = np.arange(120_000) / FS
    rng = np.random.default_rng(3)
    x = sum(0.1 * np.cos(2 * np.pi * k * 29.56 * t + rng.uniform(0, 6.3)) for k in range(2, 11))
    x = x + 0.5 * np.cos(2 * np.pi * 60.0 * t) + rng.normal(size=t.size)
    est = jb.find_shaft_speed(x, FS, (50.0, 66.7))
    assert est.shaft_hz == pytest.approx(2 * 29.56, abs=0.01) and est.reliable


def test_without_a_guess_a_strong_comb_at_three_times_the_speed_gives_the_third():
    # Harmonics 3, 6, ..., 30 of 11.3 Hz strong, the others weak: the capped sum is
    # highest at 33.9 Hz; its third's own harmonics (1, 2, 4, 5, 7, ...) are there, its
    # half's fundamental (16.95 Hz) is not.
    est = jb.find_shaft_speed(_series(11.3, [0.3 if k % 3 == 0 else 0.05
                                             for k in range(1, 31)]), FS)
    assert est.submultiple == 3 and est.reliable
    assert est.shaft_hz == pytest.approx(11.3, abs=0.01)


def test_without_a_guess_weak_half_order_lines_do_not_halve_the_speed():
    # 30 Hz with 10 harmonics, plus looseness-like lines at 0.5 and 1.5 times (u ~ 30):
    # the half has its fundamental and one more own harmonic, not the two more required.
    t = np.arange(120_000) / FS
    x = _series(30.0, [0.1] * 10) + sum(0.04 * np.cos(2 * np.pi * f * t) for f in (15, 45))
    est = jb.find_shaft_speed(x, FS)
    assert est.submultiple == 1 and est.shaft_hz == pytest.approx(30.0, abs=0.01)


def test_without_a_guess_a_speed_below_the_range_is_flagged():
    # A 4 Hz shaft searched over 5-100 Hz: the best candidate in range is 8 Hz, whose half
    # (below the range) has its own odd harmonics; it is taken, and flagged at the edge.
    est = jb.find_shaft_speed(_series(4.0, [0.1] * 20), FS)
    assert est.shaft_hz == pytest.approx(4.0, abs=0.01) and est.submultiple == 2
    assert est.at_search_edge and not est.reliable


def test_without_a_guess_constant_and_empty_records_are_refused():
    with pytest.raises(ValueError, match="constant"):
        jb.find_shaft_speed(np.zeros(120_000), FS)
    with pytest.raises(ValueError, match="1-D with samples"):
        jb.find_shaft_speed(np.zeros(0), FS)
    with pytest.raises(ValueError, match=r"range_hz must be \(low, high\)"):
        jb.find_shaft_speed(_series(29.0, [0.1] * 10), FS, (10.0,))
def test_cli_finds_the_speed_of_a_file_without_one_or_a_nominal_speed(data_dir, tmp_path,
                                                                      capsys):
    # The same inner-race record as an .npz without rpm (no CWRU name, no nominal speed):
    # the speed is found without a guess, said so, and the fault named at it.
    rec = jb.load_cwru(data_dir / "cwru" / "12k_drive_end" / "12k_Drive_End_IR007_1_106.mat")
    path = tmp_path / "record.npz"
    np.savez(path, acceleration=np.asarray(rec.signal[:120_000]), fs=rec.fs)
    assert main(["diagnose", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["rpm_source"] == "signal" and out["fault"] == "inner_race"
    assert out["rpm"] == pytest.approx(rec.rpm, rel=5e-3)
    assert "without a guess" in captured.err and "300-6000 rpm" in captured.err
    assert main(["diagnose", str(path), "--rpm-range", "2000", "1000"]) == 2
    assert "low end must be below" in capsys.readouterr().err
    # Noise: no series of shaft harmonics, so the speed must be given.
    np.savez(path, acceleration=np.random.default_rng(0).normal(size=120_000), fs=rec.fs)
    assert main(["diagnose", str(path), "--json"]) == 2
    err = capsys.readouterr().err
    assert "no clear series of shaft harmonics in 300-6000 rpm" in err and "pass --rpm" in err
