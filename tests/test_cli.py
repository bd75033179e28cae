"""The `jaxbearing simulate` command-line contract."""

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import CWRU

from jaxbearing.cli import main


def test_simulate_writes_the_contracted_npz(tmp_path):
    out = tmp_path / "or.npz"
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"kr": 4.5e9, "slip": 0.01}))
    rc = main(["simulate", "--bearing", "cwru-6205-de", "--fault", "outer", "--rpm", "1797",
               "--duration", "0.05", "--fs", "48000", "--load", "800", "--depth", "1e-5",
               "--width", "0.04", "--params", str(params), "--seed", "3", "--out", str(out),
               "--plot", str(tmp_path / "or.png")])
    assert rc == 0
    data = np.load(out)
    assert data["acceleration"].dtype == np.float64 and data["acceleration"].ndim == 1
    assert data["acceleration"].size == 2400
    assert float(data["fs"]) == 48000.0
    assert np.allclose(np.diff(data["t"]), 1 / 48000.0)
    assert str(data["bearing"]) == "cwru-6205-de" and str(data["fault"]) == "outer"
    assert float(data["rpm"]) == 1797.0
    stored = json.loads(str(data["parameters"]))
    assert stored["kr"] == 4.5e9 and stored["slip"] == 0.01
    assert stored["kb"] == pytest.approx(float(CWRU.hertz_constant()))
    assert (tmp_path / "or.png").stat().st_size > 10_000
    assert np.std(data["acceleration"]) > 0


def test_simulate_progress_bar_leaves_the_signal_unchanged(tmp_path, capsys):
    args = ["simulate", "--fault", "inner", "--rpm", "1797", "--duration", "0.005",
            "--seed", "1"]
    assert main(args + ["--out", str(tmp_path / "plain.npz")]) == 0
    capsys.readouterr()
    assert main(args + ["--progress", "--out", str(tmp_path / "bar.npz")]) == 0
    err = capsys.readouterr().err
    assert "compiling the simulation" in err and "100.00%" in err  # tqdm's bar, finished
    plain, bar = np.load(tmp_path / "plain.npz"), np.load(tmp_path / "bar.npz")
    np.testing.assert_array_equal(plain["acceleration"], bar["acceleration"])


def test_simulate_adaptive_steps_give_the_fixed_grid_record(tmp_path):
    args = ["simulate", "--fault", "outer", "--rpm", "1797", "--duration", "0.02",
            "--seed", "2", "--no-progress"]
    assert main(args + ["--out", str(tmp_path / "fixed.npz")]) == 0
    assert main(args + ["--rtol", "1e-6", "--out", str(tmp_path / "pid.npz")]) == 0
    fixed, pid = np.load(tmp_path / "fixed.npz"), np.load(tmp_path / "pid.npz")
    assert np.isnan(float(fixed["rtol"])) and float(pid["rtol"]) == 1e-6
    assert float(pid["dt"]) > 5 * float(fixed["dt"])  # read on the coarser 8 us grid
    rms = [np.sqrt(np.mean(d["acceleration"] ** 2)) for d in (fixed, pid)]
    # the work-precision benchmark: 3e-5 worst of 64 members at rtol 1e-6 (1.1e-5 measured
    # on a record like this one)
    assert rms[1] == pytest.approx(rms[0], rel=1e-4)


def test_simulate_float32_follows_float64(tmp_path, capsys):
    """`--dtype float32`: the record is stored in float64 with its dtype named, and its
    RMS is float64's to 1e-4 (1e-6 to 2e-5 measured on 0.02-1 s records)."""
    args = ["simulate", "--fault", "outer", "--rpm", "1797", "--duration", "0.02",
            "--seed", "2", "--no-progress"]
    assert main(args + ["--out", str(tmp_path / "f64.npz")]) == 0
    assert main(args + ["--dtype", "float32", "--out", str(tmp_path / "f32.npz")]) == 0
    f64, f32 = np.load(tmp_path / "f64.npz"), np.load(tmp_path / "f32.npz")
    assert str(f64["dtype"]) == "float64" and str(f32["dtype"]) == "float32"
    assert f32["acceleration"].dtype == np.float64
    rms = [np.sqrt(np.mean(d["acceleration"] ** 2)) for d in (f64, f32)]
    assert rms[1] == pytest.approx(rms[0], rel=1e-4)
    assert not np.array_equal(f64["acceleration"], f32["acceleration"])
    # adaptive steps and float32 are refused, in the options' words
    rc = main(args + ["--dtype", "float32", "--rtol", "1e-6", "--out",
                      str(tmp_path / "pid32.npz")])
    err = capsys.readouterr().err
    assert rc == 2 and "--dtype float32 runs on the fixed grid only: drop --rtol" in err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--rpm", "1797", "--rtol", "0.5"], "--rtol must be below 0.1"),
        (["--rpm", "-5"], "argument --rpm: must be a positive number"),
        (["--rpm", "1797", "--fault", "outer", "--width", "9"], "a full turn"),
        (["--rpm", "1797", "--params", "MISSING.json"], "MISSING.json: no such file"),
        (["--rpm", "1797", "--fs", "nan"], "argument --fs: must be finite"),
    ],
)
def test_bad_values_get_a_one_line_error_and_nonzero_exit(tmp_path, extra, message, capsys):
    rc = main(["simulate", *extra, "--duration", "0.01", "--out", str(tmp_path / "x.npz")])
    err = capsys.readouterr().err
    assert rc == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_bad_params_file_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"kr": -1.0}))
    rc = main(["simulate", "--rpm", "1797", "--duration", "0.01", "--params", str(bad),
               "--out", str(tmp_path / "x.npz")])
    assert rc == 2
    assert "kr must be > 0" in capsys.readouterr().err


def test_console_script_help_documents_every_option():
    text = subprocess.run([sys.executable, "-m", "jaxbearing.cli", "simulate", "--help"],
                          capture_output=True, text=True, check=True).stdout
    for option in ("--bearing", "--fault", "--rpm", "--duration", "--fs", "--load",
                   "--depth", "--width", "--params", "--seed", "--out", "--plot"):
        assert option in text
    bad = subprocess.run([sys.executable, "-m", "jaxbearing.cli", "simulate", "--fault",
                          "cage", "--rpm", "1", "--out", "x.npz"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


@pytest.mark.parametrize("command", [[], ["simulate"], ["diagnose"], ["identify"], ["rul"]])
def test_every_help_page_prints(command, capsys):
    # argparse %-formats help strings: a lone "%" in one of them breaks every --help.
    assert main([*command, "--help"]) == 0
    text = capsys.readouterr().out
    assert "usage: jaxbearing" in text and len(text.splitlines()) > 5


def test_diagnose_json_contract(data_dir, capsys):
    path = data_dir / "cwru" / "12k_drive_end" / "12k_Drive_End_OR007@6_0_130.mat"
    assert main(["diagnose", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fault"] == "outer_race"
    assert out["fault_frequency_hz"] == pytest.approx(out["theoretical_frequency_hz"], rel=5e-3)
    assert set(out["scores"]) == {"outer_race", "inner_race", "ball", "normal"}
    lo, hi = out["band_hz"]
    assert 0 < lo < hi <= 6000
    # Extensions: p-values per family, the false-alarm rate, the fitted speed factor.
    assert set(out["p_values"]) == {"outer_race", "inner_race", "ball"}
    assert out["alpha"] == 0.01 and out["domain"] == "time"
    assert out["p_values"]["outer_race"] < out["alpha"] / 3
    assert out["fault_frequency_hz"] == pytest.approx(
        out["theoretical_frequency_hz"] * out["speed_scale"], rel=1e-9)
    assert main(["diagnose", str(path), "--alpha", "1.5"]) == 2
    assert "--alpha" in capsys.readouterr().err


def test_diagnose_methods_option(capsys):
    runs = {}
    for methods in ("kurtogram,ies", "kurtogram", "ies"):
        assert main(["diagnose", "--example", "outer", "--methods", methods, "--json"]) == 0
        runs[methods] = json.loads(capsys.readouterr().out)
    both = runs["kurtogram,ies"]
    assert both["fault"] == "outer_race" and both["method"] in ("kurtogram", "ies")
    for fam, p in both["p_values"].items():  # the smallest of the two, times two
        alone = min(runs["kurtogram"]["p_values"][fam], runs["ies"]["p_values"][fam])
        assert p == pytest.approx(min(1.0, 2 * alone), rel=1e-6, abs=1e-300)
    assert main(["diagnose", "--example", "outer", "--methods", "ies,envelope"]) == 2
    err = capsys.readouterr().err
    assert "--methods" in err and "envelope" in err and len(err.strip().splitlines()) == 1


def test_diagnose_reads_simulate_output_and_plots(tmp_path, capsys):
    npz = tmp_path / "ir.npz"
    assert main(["simulate", "--fault", "inner", "--rpm", "1797", "--duration", "0.5",
                 "--out", str(npz)]) == 0
    capsys.readouterr()
    assert main(["diagnose", str(npz), "--json", "--plot", str(tmp_path / "d.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["fault"] == "inner_race" and out["rpm"] == 1797.0
    assert (tmp_path / "d.png").stat().st_size > 10_000


def test_diagnose_unknown_speed_or_rate_is_a_one_line_error(tmp_path, capsys):
    import scipy.io

    path = tmp_path / "105.mat"
    scipy.io.savemat(path, {"X105_DE_time": np.random.default_rng(0).normal(size=(30_000, 1))})
    assert main(["diagnose", str(path), "--rpm", "1797"]) == 2
    err = capsys.readouterr().err
    assert "sampling rate" in err and len(err.strip().splitlines()) == 1
    assert main(["diagnose", str(path), "--fs", "12000"]) == 2
    err = capsys.readouterr().err
    # Noise of 2.5 s: no shaft speed in the file, and too short to find one without a guess.
    assert "states no shaft speed" in err and "needs at least 8 s" in err
    assert "pass --rpm" in err and len(err.strip().splitlines()) == 1
    assert main(["diagnose", str(path), "--fs", "12000", "--rpm", "1797", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fault"] == "normal"


def test_diagnose_reads_a_column_of_samples_and_a_plain_npz(tmp_path, capsys):
    from jaxbearing.data import example_recording

    rec = example_recording("inner")
    column, plain = tmp_path / "ir.csv", tmp_path / "ir.npz"
    column.write_text("acc_g\n" + "\n".join(f"{v:.9g}" for v in rec.signal))
    np.savez(plain, rec.signal)  # 'arr_0', no fs
    runs = []
    for path in (column, plain):
        assert main(["diagnose", str(path), "--rpm", "1797"]) == 2  # no rate
        err = capsys.readouterr().err
        assert "--fs" in err and path.name in err and len(err.strip().splitlines()) == 1
        assert main(["diagnose", str(path), "--rpm", "1797", "--fs", "12000", "--json"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["fault"] == runs[1]["fault"] == "inner_race"
    assert runs[0]["p_values"] == pytest.approx(runs[1]["p_values"], rel=1e-6)


def test_diagnose_warns_when_the_shaft_runs_at_twice_the_stated_speed(tmp_path, capsys):
    # The inner-race excerpt (12 kHz) stored as if it were sampled at 24 kHz: every line
    # sits at twice its frequency, the shaft's harmonics at twice the file's 1797 rpm.
    from jaxbearing.data import example_recording

    rec = example_recording("inner")
    path = tmp_path / "wrong_rate.npz"
    np.savez(path, acceleration=rec.signal, fs=24_000.0, rpm=1797.0)
    assert main(["diagnose", str(path)]) == 0
    err = capsys.readouterr().err
    assert "twice the file" in err and "sampling rate" in err


def test_diagnose_too_short_record_is_named_before_the_speed(tmp_path, capsys):
    path = tmp_path / "acc_00001.csv"  # a FEMTO snapshot outside its BearingX_Y folder
    rows = np.random.default_rng(0).normal(size=(2560, 2))
    path.write_text("\n".join(f"9,39,39,{65431 + i},{a:.4f},{b:.4f}"
                              for i, (a, b) in enumerate(rows)))
    assert main(["diagnose", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and path.name in err and "too short" in err
    assert "0.1 s" in err and "--rpm" not in err


def test_version_and_python_dash_m(capsys):
    import jaxbearing as jb

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"jaxbearing {jb.__version__}"
    out = subprocess.run([sys.executable, "-m", "jaxbearing", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == f"jaxbearing {jb.__version__}"
