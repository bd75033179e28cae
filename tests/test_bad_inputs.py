"""Every bad input of issue 13 gets a clear error (one line, exit code 2 at the command
line; `ValueError`/`TypeError` with the same message in the API) or, where the input is
legal but implausible, a warning that says the plausible range. One test per case."""

import json

import jax
import numpy as np
import pytest
import scipy.io
from helpers import CWRU

import jaxbearing as jb
from jaxbearing.cli import main


TUTORIAL_ROWS = [(100 * i, 0.01 * np.exp(0.0003 * 100 * i)) for i in range(16)]


def run_cli(capsys, *argv):
    """(exit code, stderr lines, stdout) of one in-process command."""
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return rc, captured.err.strip().splitlines(), captured.out


def assert_one_line_error(capsys, argv, *phrases):
    rc, err, _ = run_cli(capsys, *argv)
    assert rc == 2, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0] and "error:" in err[0]
    for phrase in phrases:
        assert phrase in err[0], err[0]
    return err[0]


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(0)
    (tmp_path / "empty.npz").write_bytes(b"")
    (tmp_path / "text.npz").write_text("hello, I am text\n")
    scipy.io.savemat(tmp_path / "unknown.mat", {"foo": np.arange(100.0)})
    scipy.io.savemat(tmp_path / "12k_short.mat",
                     {"X100_DE_time": rng.normal(size=(30_000, 1)), "X100RPM": [[1797.0]]})
    # A 12 kHz CWRU-named record (random data: only its name and layout matter here).
    scipy.io.savemat(tmp_path / "12k_Drive_End_IR007_0_105.mat",
                     {"X105_DE_time": rng.normal(size=(30_000, 1)), "X105RPM": [[1797.0]]})
    (tmp_path / "empty.csv").write_text("")
    rows = "\n".join(f"{c},{a:.5f}" for c, a in TUTORIAL_ROWS)
    (tmp_path / "crack.csv").write_text("cycles,crack_m\n" + rows + "\n")
    falling = "\n".join(f"{c},{a:.5f}" for (c, _), (_, a) in
                        zip(TUTORIAL_ROWS, TUTORIAL_ROWS[::-1]))
    (tmp_path / "falling.csv").write_text("cycles,crack_m\n" + falling + "\n")
    return tmp_path


# --- tracebacks --------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["diagnose", "identify"])
def test_empty_npz_is_named_not_an_eoferror(files, capsys, command):
    extra = ["--out", files / "p.json"] if command == "identify" else []
    assert_one_line_error(capsys, [command, files / "empty.npz", *extra],
                          "empty.npz: not an .npz archive (an empty file)")


def test_envelope_spectrum_with_zero_rate_is_a_value_error():
    with pytest.raises(ValueError, match="sampling rate fs must be a positive number"):
        jb.envelope_spectrum(np.ones(100), 0.0)


def test_diagnose_takes_a_preset_name_and_refuses_other_types():
    x = np.random.default_rng(1).normal(size=24_000)
    by_name = jb.diagnose(x, 12_000.0, 29.95, "cwru-6205-de")
    by_geometry = jb.diagnose(x, 12_000.0, 29.95, CWRU)
    assert by_name.scores == by_geometry.scores
    with pytest.raises(TypeError, match="geometry must be a BearingGeometry or a preset"):
        jb.diagnose(x, 12_000.0, 29.95, 6205)
    with pytest.raises(ValueError, match="unknown bearing"):
        jb.diagnose(x, 12_000.0, 29.95, "skf-9999")


def test_simulate_with_an_integer_key_is_a_type_error():
    model = jb.BearingModel.default(CWRU)
    with pytest.raises(TypeError, match=r"key must be a JAX PRNG key such as jax.random.key"):
        jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0), duration=0.01,
                    fs=48_000.0, key=0)


@pytest.mark.parametrize("values, message", [([], "empty"), ([1.0, np.nan], "are NaN")])
def test_percentiles_of_nothing_or_nan_is_a_value_error(values, message):
    with pytest.raises(ValueError, match=message):
        jb.percentiles(values)
    # inf ("never fails within the horizon") is a value: the largest
    assert jb.percentiles([1.0, 2.0, np.inf], qs=(0, 25, 50, 75, 100)) == {
        "0": 1.0, "25": 1.5, "50": 2.0, "75": np.inf, "100": np.inf}


def _posterior(n=64, a0=0.01):
    rng = np.random.default_rng(0)
    return {"m": 3.8 + 0.05 * rng.normal(size=n), "log_c": np.full(n, -22.33),
            "s": np.full(n, 0.01), "a0": np.full(n, a0)}


def test_rul_threshold_below_the_current_crack_is_rul_zero():
    # A threshold the crack has passed already: every sample has failed, RUL 0 (no
    # traceback, no negative RUL), with and without noise; percentiles work on it.
    for noise in (False, True):
        rul = jb.rul_samples(_posterior(), 1500.0, 0.005, 75.0, key=jax.random.key(0),
                             noise=noise)
        assert np.all(rul == 0.0)
        assert jb.percentiles(rul) == {"5": 0.0, "50": 0.0, "95": 0.0}
    # Between a0 (0.01) and the crack predicted now (about 0.016 at cycle 1500).
    now = float(np.median(jb.paris_crack(1500.0, _posterior()["m"], np.exp(-22.33), 75.0,
                                         0.01)))
    assert 0.011 < now
    rul = jb.rul_samples(_posterior(), 1500.0, 0.0105, 75.0, noise=False)
    assert np.all(rul == 0.0)


def test_rul_with_a0_above_the_threshold_is_a_one_line_error(files, capsys):
    assert_one_line_error(capsys, ["rul", "--csv", files / "crack.csv", "--threshold", "0.05",
                                   "--a0", "0.1"], "--a0 0.1 is at or above --threshold")


# --- messages that mislead ------------------------------------------------------------------


def test_text_renamed_npz_is_not_called_pickled(files, capsys):
    line = assert_one_line_error(capsys, ["diagnose", files / "text.npz"],
                                 "not an .npz archive")
    assert "pickle" not in line


def test_mat_with_one_unknown_variable_is_an_unknown_layout(files, capsys):
    line = assert_one_line_error(capsys, ["diagnose", files / "unknown.mat"],
                                 "unknown .mat layout", "foo")
    assert "Paderborn layout" not in line


def test_cwru_rate_is_read_from_a_12k_prefix_even_for_an_unknown_name(files):
    rec = jb.load_recording(files / "12k_short.mat")
    assert rec.fs == 12_000.0 and rec.rpm == 1797.0 and rec.label is None


def test_cwru_without_rate_says_what_the_name_should_look_like(tmp_path):
    scipy.io.savemat(tmp_path / "short.mat", {"X1_DE_time": np.ones((100, 1))})
    with pytest.raises(ValueError, match="does not start with 12k_, 48k_ or normal_"):
        jb.load_cwru(tmp_path / "short.mat")


def test_rul_csv_on_a_binary_file_says_not_text(files, capsys):
    assert_one_line_error(capsys, ["rul", "--csv", files / "unknown.mat", "--threshold",
                                   "0.05"], "unknown.mat: not a text (CSV) file")


def test_negative_load_prints_a_number_not_an_array(capsys, tmp_path):
    line = assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--load", "-1000",
                                          "--out", tmp_path / "s.npz"], "--load", "-1000")
    assert "Array" not in line and "dtype" not in line
    with pytest.raises(ValueError, match=r"radial load \(N\) must be >= 0, got -1000$"):
        jb.OperatingConditions.from_rpm(1797.0, -1000.0)


@pytest.mark.parametrize("value, phrase", [("0", "argument --dt-max: must be a positive"),
                                           ("1e-3", "lower --dt-max below")])
def test_dt_max_errors_name_the_option(capsys, tmp_path, value, phrase):
    line = assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--duration", "0.01",
                                          "--dt-max", value, "--out", tmp_path / "s.npz"],
                                 phrase)
    assert "SimulationConfig" not in line and "dt_max" not in line


def test_empty_csv_is_one_line_without_library_warning(files, capsys):
    assert_one_line_error(capsys, ["diagnose", files / "empty.csv"],
                          "empty.csv: the file is empty")
    assert_one_line_error(capsys, ["rul", "--csv", files / "empty.csv", "--threshold",
                                   "0.05"], "empty.csv: the file is empty")


@pytest.mark.parametrize("form", [["--depth", "-1e-5"], ["--depth=-1e-5"]])
def test_negative_depth_in_exponent_notation_is_a_value(capsys, tmp_path, form):
    assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--fault", "outer", *form,
                                   "--out", tmp_path / "s.npz"],
                          "argument --depth: must be >= 0, got -1e-5")


# --- silent garbage -------------------------------------------------------------------------


def test_fs_that_contradicts_the_cwru_name_is_an_error(files, capsys):
    assert_one_line_error(capsys, ["diagnose", files / "12k_Drive_End_IR007_0_105.mat",
                                   "--fs", "48000"], "fs = 48000 Hz contradicts the file name",
                          "12000 Hz")
    # agreeing is fine
    assert jb.load_recording(files / "12k_Drive_End_IR007_0_105.mat", fs=12_000.0).fs == 12e3


def test_fs_that_contradicts_an_npz_is_an_error(tmp_path):
    np.savez(tmp_path / "s.npz", acceleration=np.ones(100) + np.arange(100), fs=48_000.0)
    with pytest.raises(ValueError, match="contradicts the file's 48000 Hz"):
        jb.load_recording(tmp_path / "s.npz", fs=12_000.0)


def test_diagnose_speed_whose_lines_leave_the_spectrum_is_an_error(files, capsys):
    # 1e6 rpm is also implausible, so its warning comes first; then one error line.
    rc, err, _ = run_cli(capsys, "diagnose", files / "12k_Drive_End_IR007_0_105.mat",
                         "--rpm", "1e6")
    assert rc == 2, err
    assert len(err) == 2, err
    assert "warning:" in err[0] and "outside the plausible range" in err[0], err
    assert "error:" in err[1] and "Traceback" not in err[1], err
    assert "above what fs = 12000 Hz resolves" in err[1], err
    x = np.random.default_rng(2).normal(size=24_000)
    with pytest.warns(jb.ImplausibleInputWarning, match="1 rpm is outside"):
        with pytest.raises(ValueError, match="lowest fault line"):
            jb.diagnose(x, 12_000.0, 1 / 60, CWRU)


@pytest.mark.parametrize(
    "kwargs, phrase",
    [
        ({"rpm": 1.0}, "shaft speed 1 rpm is outside the plausible range 60-60000 rpm"),
        ({"rpm": 1e6}, "shaft speed 1e+06 rpm is outside the plausible range"),
        ({"load": 0.0}, "no ball is loaded"),
        ({"noise": 1e6}, "sensor noise 1e+06 m/s^2 is outside the plausible range 0-100"),
        ({"fs": 2000.0}, "below twice the model's resonance"),
    ],
)
def test_implausible_inputs_are_warned_with_the_plausible_range(kwargs, phrase):
    model = jb.BearingModel.default(CWRU)
    operating = jb.OperatingConditions.from_rpm(kwargs.get("rpm", 1797.0),
                                                kwargs.get("load", 1000.0))
    notes = jb.implausible(model, operating, kwargs.get("fs", 48_000.0),
                           kwargs.get("noise", 0.0))
    assert len(notes) == 1 and phrase in notes[0], notes
    assert jb.implausible(model, jb.OperatingConditions.from_rpm(1797.0), 48_000.0, 0.1) == []


@pytest.mark.parametrize("option, value, phrase", [
    ("--fs", "2000", "below twice the model's resonance"),
    ("--noise", "1e6", "sensor noise 1e+06 m/s^2"),
    ("--rpm", "1", "shaft speed 1 rpm"),
    ("--rpm", "1e6", "shaft speed 1e+06 rpm"),
])
def test_cli_warns_once_on_implausible_values(capsys, tmp_path, option, value, phrase):
    argv = {"--rpm": "1797", "--fs": "48000", "--noise": "0"} | {option: value}
    rc, err, out = run_cli(capsys, "simulate", *[a for kv in argv.items() for a in kv],
                           "--duration", "0.01", "--out", tmp_path / "s.npz")
    assert rc == 0 and "wrote" in out
    assert len(err) == 1 and err[0].startswith("jaxbearing simulate: warning: "), err
    assert phrase in err[0]


def test_depth_or_width_without_a_fault_is_an_error(capsys, tmp_path):
    assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--depth", "1", "--out",
                                   tmp_path / "s.npz"], "--depth without a fault")
    assert not (tmp_path / "s.npz").exists()


def test_simulate_warns_and_the_cli_prints_one_warning_line(capsys, tmp_path):
    model = jb.BearingModel.default(CWRU)
    with pytest.warns(jb.ImplausibleInputWarning, match="no ball is loaded"):
        jb.simulate(model, jb.OperatingConditions.from_rpm(1797.0, 0.0), duration=0.005,
                    fs=48_000.0, key=jax.random.key(0))
    rc, err, out = run_cli(capsys, "simulate", "--rpm", "1797", "--load", "0", "--duration",
                           "0.005", "--out", tmp_path / "s.npz")
    assert rc == 0 and "wrote" in out
    assert err == [e for e in err if e.startswith("jaxbearing simulate: warning: ")]
    assert len(err) == 1 and "no ball is loaded" in err[0]


def test_spall_deeper_than_the_ball_is_an_error():
    with pytest.raises(ValueError, match="deeper than the ball's diameter"):
        jb.BearingModel.default(CWRU, (jb.OuterRaceFault(width=0.03, depth=1.0),))


def test_negative_refine_steps_is_refused_at_parse_time(files, capsys):
    assert_one_line_error(capsys, ["identify", files / "12k_Drive_End_IR007_0_105.mat",
                                   "--refine-steps=-1", "--out", files / "p.json"],
                          "argument --refine-steps: must be an integer >= 0, got -1")


def test_rul_on_a_falling_crack_series_is_an_error(files, capsys):
    assert_one_line_error(capsys, ["rul", "--csv", files / "falling.csv", "--threshold",
                                   "0.05"], "do not grow")


@pytest.mark.parametrize("fn", ["ftf", "bpfo", "bpfi", "bsf", "fault_frequencies"])
def test_fault_frequency_of_a_negative_speed_is_an_error(fn):
    with pytest.raises(ValueError, match=r"shaft speed \(Hz\) must be >= 0, got -30"):
        getattr(CWRU, fn)(-30.0)


@pytest.mark.parametrize("band, phrase", [((7000, 8000), "above the Nyquist"),
                                          ((3000, 1000), "empty or inverted"),
                                          ((-100, 1000), "below 0 Hz")])
def test_envelope_band_outside_the_spectrum_is_an_error(band, phrase):
    with pytest.raises(ValueError, match=phrase):
        jb.envelope_spectrum(np.random.default_rng(0).normal(size=1000), 12_000.0, band)


@pytest.mark.parametrize("lo, hi, phrase", [(300.0, 100.0, "lo <= hi"),
                                            (7000.0, 8000.0, "no spectral line")])
def test_peak_in_band_outside_or_inverted_is_an_error(lo, hi, phrase):
    f = np.fft.rfftfreq(1000, 1 / 12_000.0)
    with pytest.raises(ValueError, match=phrase):
        jb.peak_in_band(f, np.ones_like(f), lo, hi)


@pytest.mark.parametrize("threshold, phrase", [(-0.05, "threshold must be > 0"),
                                               (np.nan, "threshold must be finite")])
def test_rul_samples_threshold_negative_or_nan_is_an_error(threshold, phrase):
    with pytest.raises(ValueError, match=phrase):
        jb.rul_samples(_posterior(), 1500.0, threshold, 75.0, key=jax.random.key(0))


def test_from_rpm_zero_is_an_error_but_statics_at_rest_stay_legal():
    with pytest.raises(ValueError, match=r"shaft speed \(rpm\) must be > 0"):
        jb.OperatingConditions.from_rpm(0.0)
    assert float(jb.OperatingConditions.constant(0.0, 1000.0).speed_hz(0.0)) == 0.0


def test_make_problem_band_above_nyquist_is_an_error():
    x = np.random.default_rng(0).normal(size=4096)
    with pytest.raises(ValueError, match="above the Nyquist frequency 6000 Hz"):
        jb.make_problem(jb.BearingModel.default(CWRU), jb.OperatingConditions.from_rpm(1797.0),
                        x, 12_000.0, band=(3000.0, 9000.0), target_hz=107.4,
                        key=jax.random.key(0))


# --- outputs -------------------------------------------------------------------------------


def test_outputs_are_checked_before_computing_and_folders_made(capsys, tmp_path):
    # --plot into a missing folder: both folders are created, both files written.
    rc, _, _ = run_cli(capsys, "simulate", "--rpm", "1797", "--duration", "0.01", "--out",
                       tmp_path / "w" / "s.npz", "--plot", tmp_path / "missing" / "dir" / "s.png")
    assert rc == 0
    assert (tmp_path / "w" / "s.npz").is_file()
    assert (tmp_path / "missing" / "dir" / "s.png").is_file()
    # An unwritable --plot fails before the .npz is written.
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--duration", "0.01", "--out",
                                   tmp_path / "v" / "s.npz", "--plot", blocker / "s.png"],
                          "--plot", "is a file, not a folder")
    assert not (tmp_path / "v" / "s.npz").exists()


def test_identify_unwritable_out_fails_before_computing(files, capsys):
    blocker = files / "file"
    blocker.write_text("")
    assert_one_line_error(capsys, ["identify", files / "12k_Drive_End_IR007_0_105.mat",
                                   "--out", blocker / "p.json"], "is a file, not a folder")


def test_atomic_write_keeps_the_usual_file_mode(tmp_path):
    import os
    import stat

    from jaxbearing._outputs import write_text

    write_text(tmp_path / "new.json", "{}")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE((tmp_path / "new.json").stat().st_mode) == 0o666 & ~mask
    (tmp_path / "old.json").write_text("{}")
    (tmp_path / "old.json").chmod(0o640)
    write_text(tmp_path / "old.json", "[]")
    assert stat.S_IMODE((tmp_path / "old.json").stat().st_mode) == 0o640


def test_atomic_write_leaves_the_old_file_when_interrupted(tmp_path):
    from jaxbearing._outputs import atomic_path

    target = tmp_path / "r.json"
    target.write_text(json.dumps({"old": 1}))
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text('{"new": ')  # half written
        raise KeyboardInterrupt
    assert json.loads(target.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary left


def test_readme_plots_into_the_ignored_out_folder():
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    for line in readme.splitlines():
        if line.startswith("jaxbearing ") and "--plot" in line:
            target = line.split("--plot", 1)[1].split()[0]
            assert target.startswith("out/"), line
    assert "/out/" in (root / ".gitignore").read_text().split()


def test_contact_forces_without_slip_table_means_no_slip():
    model = jb.BearingModel.default(CWRU, slip=0.0)
    operating = jb.OperatingConditions.constant(0.0, 1000.0)
    q = np.asarray(jb.static_equilibrium(model, operating)[0])
    fx, fy = model.contact_forces(0.0, q, operating, None)
    assert float(fy) == pytest.approx(-1000.0, rel=1e-6)  # the balls carry the load
    # with a slip amplitude of 0, any drawn table gives the same forces as None
    table = jb.SlipTable.draw(CWRU.n_balls, key=jax.random.key(0))
    fx2, fy2 = model.contact_forces(0.0, q, operating, table)
    assert float(fy2) == pytest.approx(float(fy), rel=1e-12)
    with pytest.raises(TypeError, match="slip must be a SlipTable or None"):
        model.contact_forces(0.0, q, operating, 0.02)


# --- found by a new user's trial ------------------------------------------------------------


def test_params_with_an_unknown_fault_kind_or_a_text_position(capsys, tmp_path):
    for fault, phrase in (({"kind": "banana"}, "fault kind 'banana'"),
                          ({"kind": "outer_race", "position": "x"},
                           "spall position must be a number")):
        params = tmp_path / "p.json"
        params.write_text(json.dumps({"parameters": {}, "fault": fault}))
        assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--params", params,
                                       "--out", tmp_path / "s.npz"], phrase)


@pytest.mark.parametrize("extra", [["--duration", "1e9"], ["--dt-max", "1e-12"],
                                   ["--fs", "1e7", "--duration", "50"]])
def test_runs_too_large_are_refused_before_they_start(capsys, tmp_path, extra):
    assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--duration", "0.01", *extra,
                                   "--out", tmp_path / "s.npz"], "integration steps",
                          "the limit is")


@pytest.mark.parametrize("argv, phrase", [
    (["--seed", "99999999999999999999"], "argument --seed: must fit in 64 bits"),
    (["--rpm", "1_797"], "argument --rpm: not a number"),
    (["--dep", "1e-5"], "unrecognized arguments: --dep"),
    (["--duration", "0.01", "--bogus"], "jaxbearing simulate: error: unrecognized arguments"),
])
def test_odd_command_lines(capsys, tmp_path, argv, phrase):
    base = {"--rpm": "1797", "--out": str(tmp_path / "s.npz")}
    extra = [a for k, v in base.items() if k not in argv for a in (k, v)]
    assert_one_line_error(capsys, ["simulate", *argv, *extra], phrase)


def test_empty_output_name_and_no_leftover_folder(capsys, tmp_path, files):
    assert_one_line_error(capsys, ["simulate", "--rpm", "1797", "--out", ""], "--out is empty")
    # A refused run leaves no folder it made for its outputs.
    assert_one_line_error(capsys, ["identify", files / "12k_Drive_End_IR007_0_105.mat",
                                   "--duration", "0.02", "--out", tmp_path / "new" / "p.json"],
                          "--duration 0.02 s is 240.0 samples", ">= 0.0854 s")
    assert not (tmp_path / "new").exists()


def test_a_folder_as_the_recording(capsys, tmp_path):
    assert_one_line_error(capsys, ["diagnose", tmp_path], "is a folder, not a recording file")


def test_csv_with_a_ragged_row_or_no_final_line_end(capsys, tmp_path):
    rows = "\n".join(f"{c},{a:.5f}" for c, a in TUTORIAL_ROWS)
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("cycles,crack_m\n" + rows.replace("\n100,", "\n100,0.0101,5\n100,", 1)
                      + "\n")
    assert_one_line_error(capsys, ["rul", "--csv", ragged, "--threshold", "0.05"],
                          "line 3: not the 2 fields of the header")
    cut = tmp_path / "cut.csv"
    cut.write_text("cycles,crack_m\n" + rows)  # no final newline
    from jaxbearing.cli._rul_cmd import read_columns

    with pytest.warns(UserWarning, match="the last line has no line end"):
        read_columns(cut, "cycles", "crack_m")


def test_api_type_errors_are_clear():
    x = list(np.random.default_rng(0).normal(size=1000))
    f, a = jb.envelope_spectrum(x, 12_000.0)  # a list is an array
    assert a.shape == (501,)
    with pytest.raises(TypeError, match="sampling rate fs must be a number"):
        jb.envelope_spectrum(x, "12000")
    with pytest.raises(ValueError, match="band must be two numbers"):
        jb.envelope_spectrum(x, 12_000.0, band=2000)
    with pytest.raises(TypeError, match="signal must be an array of numbers"):
        jb.envelope_spectrum("abc", 12_000.0)
    with pytest.raises(TypeError, match=r"shaft speed \(Hz\) must be a number, got '30'"):
        CWRU.bpfo("30")
    with pytest.raises(TypeError, match="got NoneType None"):
        jb.simulate(jb.BearingModel.default(CWRU), jb.OperatingConditions.from_rpm(1797.0),
                    duration=0.01, fs=48_000.0, key=None)
    with pytest.raises(ValueError, match="fmax = 9000 Hz is above the Nyquist"):
        jb.kurtogram(np.asarray(x), 12_000.0, max_level=3, fmax=9000.0)
    assert float(jb.kurtogram(x, 12_000.0, max_level=3).best_hi) <= 6000.0  # a list
    assert float(jb.rms(x)) == pytest.approx(float(np.sqrt(np.mean(np.square(x)))))
    assert jb.bandpass(x, 12_000.0, 100.0, 2000.0).shape == (1000,)


def test_swarm_settings_and_an_all_nan_objective():
    for kwargs, phrase in (({"inertia_start": np.nan}, "inertia_start must be a finite"),
                           ({"social": -5.0}, "social must be a finite number >= 0"),
                           ({"n_particles": 2.5}, "n_particles must be an integer")):
        with pytest.raises(ValueError, match=phrase):
            jb.ParticleSwarm(**kwargs)
    with pytest.warns(RuntimeWarning, match="evaluations was NaN or inf"):
        jb.run_pso(_nan_objective, np.zeros(2), np.ones(2), key=jax.random.key(0),
                   n_iterations=1, swarm=jb.ParticleSwarm(n_particles=4))


def _nan_objective(x):
    return jax.numpy.nan * x[0]


def test_rul_samples_bad_grid_or_ragged_samples():
    with pytest.raises(ValueError, match="max_grid must be an integer >= 2"):
        jb.rul_samples(_posterior(), 1500.0, 0.05, 75.0, key=jax.random.key(0), max_grid=0)
    ragged = _posterior() | {"s": np.full(10, 0.01)}
    with pytest.raises(ValueError, match="samples must all have one shape"):
        jb.rul_samples(ragged, 1500.0, 0.05, 75.0, key=jax.random.key(0))


def test_diagnose_warns_on_an_implausible_speed():
    x = np.random.default_rng(3).normal(size=48_000)
    # The warning comes first; then the lines, below 5 Hz, are refused: their noise-floor
    # window (+-20 Hz) cannot fit above 0 Hz.
    with pytest.warns(jb.ImplausibleInputWarning, match="shaft speed 30 rpm"), \
            pytest.raises(ValueError, match="too close to 0 Hz"):
        jb.diagnose(x, 12_000.0, 0.5, CWRU)



def test_rul_warns_on_sizes_that_look_like_millimetres(capsys, tmp_path, data_dir):
    # The tutorial's sizes x 1000 (mm) ran without a word and gave an overconfident RUL:
    # the Paris law's C and the priors are in metres. One warning line now says so; the
    # metres themselves give none. --noise-prior sets the noise prior (m).
    cycles, crack = np.loadtxt(data_dir / "paris_tutorial" / "crack_measurements.csv",
                               delimiter=",", skiprows=1, unpack=True)
    mm = tmp_path / "mm.csv"
    mm.write_text("cycles,crack_m\n" + "".join(f"{n},{1000 * a}\n"
                                               for n, a in zip(cycles, crack)))
    quick = ["--samples", "10", "--warmup", "10", "--chains", "1", "--json"]
    rc, err, _ = run_cli(capsys, "rul", "--csv", mm, "--threshold", "50", "--a0-prior",
                         "10", *quick)
    # One line says so (10 draws also make NUTS's diagnostics speak).
    assert rc == 0 and sum("are they in mm?" in e for e in err) == 1, err
    m = tmp_path / "m.csv"
    m.write_text("cycles,crack_m\n" + "".join(f"{n},{a}\n" for n, a in zip(cycles, crack)))
    rc, err, out = run_cli(capsys, "rul", "--csv", m, "--threshold", "0.05",
                           "--noise-prior", "2e-3", "1e-4", *quick)
    assert rc == 0 and not any("mm?" in e for e in err)
    assert json.loads(out)["posterior"]["s"]["mean"] == pytest.approx(2e-3, rel=0.2)


def test_rul_warns_on_a_fixed_a0_above_the_first_measurement(capsys, tmp_path, data_dir):
    # A fixed a0 of 1.5x the first measurement (0.0100 m at cycle 0) ran without a word,
    # although the law's crack starts there: one warning line now says how far above it
    # is in noise means (1e-3 m, the default prior); an a0 within 3 noise means of it
    # gives none; an a0 above the largest measurement is refused before sampling.
    csv = data_dir / "paris_tutorial" / "crack_measurements.csv"
    quick = ["--samples", "10", "--warmup", "10", "--chains", "1", "--json"]
    rc, err, _ = run_cli(capsys, "rul", "--csv", csv, "--threshold", "0.05", "--a0",
                         "0.015", *quick)
    warned = [e for e in err if "above the first measurement" in e]
    assert rc == 0 and len(warned) == 1 and "5.0 noise means" in warned[0], err
    rc, err, _ = run_cli(capsys, "rul", "--csv", csv, "--threshold", "0.05", "--a0",
                         "0.0125", *quick)
    assert rc == 0 and not any("above the first measurement" in e for e in err), err
    largest = np.loadtxt(csv, delimiter=",", skiprows=1)[:, 1].max()
    assert_one_line_error(capsys, ["rul", "--csv", csv, "--threshold", "0.05", "--a0",
                                   repr(1.01 * float(largest))], "above every measurement")


@pytest.mark.parametrize("header, sep, phrases", [
    ("cycles;crack_m", ";", ("no column 'cycles'", "separated by commas")),
    ("cycles\tcrack_m", "\t", ("no column 'cycles'", "separated by commas")),
    ("crack_m,load", ",", ("no column 'cycles'", "--cycle-column and --value-column")),
])
def test_rul_csv_of_another_layout_says_what_to_change(tmp_path, capsys, header, sep,
                                                       phrases):
    rows = "\n".join(f"{c}{sep}{a:.5f}" for c, a in TUTORIAL_ROWS)
    (tmp_path / "other.csv").write_text(header + "\n" + rows + "\n")
    assert_one_line_error(capsys, ["rul", "--csv", tmp_path / "other.csv", "--threshold",
                                   "0.05"], *phrases)


def test_rul_csv_with_spaces_after_the_commas_is_read(files):
    from jaxbearing.cli._rul_cmd import read_columns

    rows = "\n".join(f"{c}, {a:.5f}" for c, a in TUTORIAL_ROWS)
    (files / "spaced.csv").write_text("cycles, crack_m\n" + rows + "\n")
    xs, ys = read_columns(files / "spaced.csv", "cycles", "crack_m")
    assert xs == [float(c) for c, _ in TUTORIAL_ROWS]
    assert ys == [float(f"{a:.5f}") for _, a in TUTORIAL_ROWS]


def test_rul_csv_nan_names_its_line_and_a_folder_is_not_a_file(files, capsys):
    rows = [f"{c},{a:.5f}" for c, a in TUTORIAL_ROWS]
    rows[3] = "300,nan"
    (files / "nan.csv").write_text("cycles,crack_m\n" + "\n".join(rows) + "\n")
    assert_one_line_error(capsys, ["rul", "--csv", files / "nan.csv", "--threshold", "0.05"],
                          "nan.csv, line 5: NaN or inf")
    assert_one_line_error(capsys, ["rul", "--csv", files, "--threshold", "0.05"],
                          "is a folder, not a file")


def test_rul_says_when_most_paths_have_already_failed(files, capsys, monkeypatch):
    # A threshold just above the last measurement: most latent paths have crossed it
    # already. Said on stderr and in the JSON, not only as a median RUL of 0.
    def rul_samples(samples, now, threshold, dsigma, **kw):
        return np.where(np.arange(100) < 70, 0.0, 250.0)

    monkeypatch.setattr(jb, "rul_samples", rul_samples)
    rc, err, out = run_cli(capsys, "rul", "--csv", files / "crack.csv", "--threshold", "0.016",
                           "--samples", "10", "--chains", "1", "--a0", "0.01", "--json")
    assert rc == 0
    assert json.loads(out)["diagnostics"]["already_failed_fraction"] == 0.7
    assert any("70% of the posterior's paths have already crossed --threshold 0.016" in e
               for e in err), err


def test_rul_counts_from_now_and_writes_its_json(files, capsys, monkeypatch, tmp_path):
    # --now moves the present past the last measurement of crack.csv: the RUL draws are
    # asked from that cycle, the unit is taken as running then (draws failed before it
    # are dropped, said on stderr and in the JSON), and --out writes the same object as
    # --json prints.
    seen = {}

    def rul_samples(samples, now, threshold, dsigma, **kw):
        seen["now"] = now
        return np.where(np.arange(100) < 30, 0.0, 250.0)  # 30 % failed before now

    monkeypatch.setattr(jb, "rul_samples", rul_samples)
    path = tmp_path / "new" / "rul.json"
    last = float(np.loadtxt(files / "crack.csv", delimiter=",", skiprows=1)[-1, 0])
    args = ["rul", "--csv", files / "crack.csv", "--threshold", "0.05", "--samples", "10",
            "--chains", "1", "--a0", "0.01", "--json"]
    rc, err, out = run_cli(capsys, *args, "--now", f"{last + 200:g}", "--out", path)
    assert rc == 0
    assert seen["now"] == last + 200
    printed = json.loads(out)
    assert printed["current_cycle"] == last + 200
    assert printed["rul_conditional_on_running_at_now"] is True
    assert printed["diagnostics"]["already_failed_fraction"] == 0.3
    assert printed["rul_percentiles"] == {"5": 250.0, "50": 250.0, "95": 250.0}
    assert any("30% of the posterior's paths reach --threshold 0.05 between" in e for e in err)
    assert json.loads(path.read_text()) == printed
    # at the last row the same draws count as RUL 0 (the model cannot tell), unconditioned
    rc, err, out = run_cli(capsys, *args)
    assert json.loads(out)["rul_conditional_on_running_at_now"] is False
    assert json.loads(out)["rul_percentiles"]["5"] == 0.0
    for bad, phrase in ((f"{last - 1:g}", "is before the last measurement"),
                        ("nan", "--now must be a finite cycle"),
                        ("inf", "--now must be a finite cycle")):
        assert_one_line_error(capsys, ["rul", "--csv", files / "crack.csv", "--threshold",
                                       "0.05", "--now", bad], phrase)
    assert_one_line_error(capsys, ["rul", "--csv", files / "crack.csv", "--threshold", "0.05",
                                   "--out", tmp_path / "rul.txt"], "must end in .json")
    monkeypatch.setattr(jb, "rul_samples", lambda *a, **k: np.zeros(100))
    assert_one_line_error(capsys, args + ["--now", f"{last + 200:g}"],
                          "every posterior path reaches --threshold 0.05 before --now")
