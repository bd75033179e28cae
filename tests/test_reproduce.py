"""`jaxbearing reproduce`: the runner, on stand-in experiment scripts (fast), and on two
real experiments at smoke size (slow)."""

import json
import pathlib

import pytest

from jaxbearing.cli import _reproduce
from jaxbearing.cli._main import main as cli


SCRIPTS = {
    # writes a table, a number and a figure
    "good": """
import argparse, json, pathlib
p = argparse.ArgumentParser(); p.add_argument("--out", type=pathlib.Path)
p.add_argument("--quick", action="store_true"); a = p.parse_args()
a.out.mkdir(parents=True, exist_ok=True)
import os
(a.out / "results.json").write_text(json.dumps({"answer": 42.5, "quick": a.quick,
    "cache": os.environ.get("JAX_COMPILATION_CACHE_DIR")}))
(a.out / "table.md").write_text("# Good table\\n\\n| x |\\n|---|\\n| 1 |\\n")
(a.out / "fig.png").write_bytes(b"png")
""",
    "broken": "raise RuntimeError('this experiment is broken on purpose')\n",
    "needs_data": "raise SystemExit('must not run: its data are missing')\n",
}


@pytest.fixture
def stand_ins(tmp_path, monkeypatch):
    folder = tmp_path / "experiments"
    folder.mkdir()
    for name, text in SCRIPTS.items():
        (folder / f"{name}.py").write_text(text)
    monkeypatch.setattr(_reproduce, "EXPERIMENTS_DIR", folder)
    monkeypatch.setattr(_reproduce, "EXPERIMENTS", (
        _reproduce.Experiment("good", "a good one", (), _reproduce._out, (1, 1)),
        _reproduce.Experiment("broken", "a broken one", (), _reproduce._out, (1, 1)),
        _reproduce.Experiment("needs_data", "one whose data are missing", ("nowhere",),
                              _reproduce._out, (1, 1)),
    ))
    return tmp_path


def test_a_failure_is_reported_and_the_others_go_on(stand_ins, monkeypatch):
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    out = stand_ins / "study"
    outcomes = _reproduce.reproduce(out, quick=True, data=stand_ins / "data", progress=False)
    status = {o.name: o.status for o in outcomes}
    assert status == {"good": "ok", "broken": "failed", "needs_data": "skipped"}
    assert "exit code 1" in outcomes[1].reason
    assert "nowhere" in outcomes[2].reason
    report = (out / "report.md").read_text()
    assert "this experiment is broken on purpose" in report  # the end of its log
    assert "### Good table" in report                        # its table, nested
    assert "![good: fig](good/fig.png)" in report
    results = json.loads((out / "results.json").read_text())
    assert results["experiments"]["good"]["results"]["results"] == {
        "answer": 42.5, "quick": True, "cache": str(out / ".jax_cache")}
    assert results["settings"]["quick"] is True
    assert results["experiments"]["broken"]["status"] == "failed"


def test_the_compilation_cache_is_shared_and_its_state_reported(stand_ins, monkeypatch):
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    out = stand_ins / "study"
    _reproduce.reproduce(out, quick=True, data=stand_ins / "data", only=["good"],
                         progress=False)
    assert "held 0 compiled programs at the start: every program" in (
        out / "report.md").read_text()
    (out / ".jax_cache").mkdir(exist_ok=True)
    (out / ".jax_cache" / "jit_f-0123-cache").write_bytes(b"x")  # one stored program
    _reproduce.reproduce(out, quick=True, data=stand_ins / "data", only=["good"],
                         force=True, progress=False)
    report = (out / "report.md").read_text()
    assert "held 1 compiled programs at the start (a warm cache" in report
    results = json.loads((out / "results.json").read_text())
    assert results["settings"]["compilation_cache_entries_at_start"] == 1


def test_a_rerun_skips_what_is_done_unless_forced(stand_ins):
    out = stand_ins / "study"
    _reproduce.reproduce(out, quick=True, data=stand_ins, progress=False)
    (out / "good" / "results.json").write_text('{"answer": "kept"}')
    again = {o.name: o.status for o in _reproduce.reproduce(out, quick=True, data=stand_ins,
                                                             progress=False)}
    assert again["good"] == "cached" and again["broken"] == "failed"  # failures rerun
    assert json.loads((out / "results.json").read_text())[
        "experiments"]["good"]["results"]["results"] == {"answer": "kept"}
    # A full run does not reuse a quick one; --force reruns.
    full = _reproduce.reproduce(out, quick=False, data=stand_ins, only=["good"],
                                progress=False)
    assert full[0].status == "ok"
    assert json.loads((out / "good" / "results.json").read_text())["quick"] is False
    forced = _reproduce.reproduce(out, quick=False, force=True, data=stand_ins,
                                  only=["good"], progress=False)
    assert forced[0].status == "ok"


def test_cli_exit_code_and_bad_input(stand_ins, capsys):
    out = stand_ins / "study"
    assert cli(["reproduce", "--out", str(out), "--quick", "--only", "good"]) == 0
    assert "good" in capsys.readouterr().out
    assert cli(["reproduce", "--out", str(out), "--only", "broken"]) == 1
    assert cli(["reproduce", "--out", str(out), "--only", "nonesuch"]) == 2
    assert "no experiment 'nonesuch'" in capsys.readouterr().err
    (stand_ins / "a_file").write_text("x")
    assert cli(["reproduce", "--out", str(stand_ins / "a_file")]) == 2
    assert "is a file" in capsys.readouterr().err


def test_timeout_stops_an_experiment(stand_ins, monkeypatch):
    (stand_ins / "experiments" / "good.py").write_text("import time; time.sleep(60)\n")
    outcomes = _reproduce.reproduce(stand_ins / "study", data=stand_ins, only=["good"],
                                    timeout=2.0, progress=False)
    assert outcomes[0].status == "failed" and "time limit" in outcomes[0].reason
    assert outcomes[0].seconds < 30


def test_relative_paths_and_stale_files(stand_ins, monkeypatch):
    # A relative --out from another folder: the children run from the repository root,
    # yet write where the parent reads. A file left by an earlier run is gone.
    monkeypatch.chdir(stand_ins)
    (stand_ins / "study" / "good").mkdir(parents=True)
    (stand_ins / "study" / "good" / "stale.md").write_text("# from an older run\n")
    outcomes = _reproduce.reproduce("study", only=["good"], data=".", progress=False)
    assert outcomes[0].status == "ok"
    report = (stand_ins / "study" / "report.md").read_text()
    assert "### Good table" in report and "older run" not in report


def test_argument_builders_match_the_scripts_options():
    # Every option the runner passes is one the script's argparse declares.
    import ast

    for exp in _reproduce.EXPERIMENTS:
        tree = ast.parse((_reproduce.EXPERIMENTS_DIR / f"{exp.name}.py").read_text())
        declared = {arg.value for node in ast.walk(tree) if isinstance(node, ast.Call)
                    and getattr(node.func, "attr", "") == "add_argument"
                    for arg in node.args if isinstance(arg, ast.Constant)}
        for quick in (True, False):
            passed = {a for a in exp.arguments(pathlib.Path("o"), pathlib.Path("d"), quick)
                      if a.startswith("--")}
            assert passed <= declared, (exp.name, passed - declared)
        assert "--quick" in declared, exp.name  # every experiment has a quick mode


def test_every_experiment_script_is_run_by_reproduce():
    scripts = {p.stem for p in _reproduce.EXPERIMENTS_DIR.glob("*.py")}
    assert scripts == {e.name for e in _reproduce.EXPERIMENTS}


@pytest.mark.slow
def test_quick_reproduce_of_two_real_experiments(tmp_path):
    out = tmp_path / "study"
    assert cli(["reproduce", "--out", str(out), "--quick", "--only", "sweep",
                "spall_size_study"]) == 0
    results = json.loads((out / "results.json").read_text())
    sweep = results["experiments"]["sweep"]["results"]["results"]
    assert sweep["members"] == 8 and sweep["failed"] == 0
    # A wider spall gives a stronger fault line at every speed and load.
    rows = {(r["rpm"], r["load_n"], r["width_rad"]): r for r in sweep["rows"]}
    for (rpm, load, width), r in rows.items():
        if width == 0.01:
            assert rows[(rpm, load, 0.03)]["line_g2"] > r["line_g2"]
    assert pathlib.Path(out / "sweep" / "sweep.png").is_file()
    assert "## spall_size_study" in (out / "report.md").read_text()
