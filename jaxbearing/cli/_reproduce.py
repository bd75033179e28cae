"""The whole study in one call: every experiment of `experiments/`, one report.

`reproduce(out)` runs each experiment script as its own process (a crash, an abort in XLA
or running out of memory ends that experiment, not the run), in the order of the data flow
(model -> diagnosis -> identification -> degradation -> prognosis), with a progress bar per
experiment, its output in `out/<name>/` and its console in `out/<name>/log.txt`. Then it
writes `out/report.md` (every table and figure the experiments wrote, with the settings,
the version and the times) and `out/results.json` (every number they wrote).

An experiment whose data are not at hand is skipped and says which path it missed; one
that fails is reported with the end of its log and the others go on. A finished
experiment leaves `out/<name>/status.json`; a rerun skips it (same `quick`, same data
folder) unless `force`; an experiment that runs starts from an empty `out/<name>/`. The
experiments share JAX's persistent compilation cache (`out/.jax_cache`, `_cache_dir`): a
program compiled once, in this run or an earlier one, is read back rather than compiled
again (diagnoses, NUTS samplers; not simulations, whose host callbacks JAX does not
store), and the report says how many programs the cache held at the start. The
scripts are those of the source checkout this package is installed from (`pip install
-e .`): a wheel carries the library, not the study.

This is a thin runner over the scripts rather than a library of experiments: each script
stays a readable, standalone record of one study (`python experiments/x.py --help`).
"""

import concurrent.futures
import dataclasses
import datetime
import json
import math
import os
import pathlib
import platform
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence


REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
EXPERIMENTS_DIR = REPOSITORY / "experiments"
COMPILATION_CACHE = ".jax_cache"  # under OUT: JAX's persistent compilation cache
DEFAULT_DATA = pathlib.Path(os.environ.get("JAXBEARING_DATA", REPOSITORY.parent / "shared"
                                           / "data"))
_FEMTO = "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv"
_IMS = "run_to_failure/ims_nasa_test2_features"


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One script of `experiments/`.

    - `name`: the script's stem, and the folder of its output.
    - `title`: what it shows, one line.
    - `needs`: paths under the data folder it reads (skipped when one is missing).
    - `arguments(out, data, quick)`: its command-line arguments.
    - `seconds`: (quick, full) expected times on 2 CPU cores, for the progress bars.
    """

    name: str
    title: str
    needs: tuple[str, ...]
    arguments: Callable[[pathlib.Path, pathlib.Path, bool], list[str]]
    seconds: tuple[float, float]


def _out(out, data, quick):
    return ["--out", str(out)] + (["--quick"] if quick else [])


def _out_data(out, data, quick):
    return ["--data", str(data)] + _out(out, data, quick)


def _femto(out, data, quick):
    # The full run as the README's table: the leave-one-bearing-out protocol chooses the
    # indicator, the shape and the truncation model (about 60 min on one core at the
    # default NUTS target acceptance 0.99, 3 GB), no simulation of the previous method.
    return (["--features", str(data / _FEMTO), "--out", str(out / "results.json")]
            + (["--quick"] if quick else ["--no-previous"]))


def _coverage(out, data, quick):
    return _out(out, data, quick)  # 200 histories per design, as the README


def _ims(out, data, quick):
    return (["--ims", str(data / _IMS), "--features", str(data / _FEMTO)]
            + _out(out, data, quick))


# seconds: (quick, full) on 2 cores, one experiment at a time; quick measured on
# 2026-12-18 (the four RUL experiments estimated from a run beside the test suite), full
# as the README's runs took.
EXPERIMENTS = (
    Experiment("simulate_faults", "simulated fault signatures: the model's envelope lines "
               "at the theoretical frequencies", (), _out, (115, 300)),
    Experiment("spall_size_study", "the thesis's studies: spall depth and width against the "
               "fault line; fault-frequency tables", (), _out, (100, 240)),
    Experiment("sweep", "a batched sweep: speed x load x spall size in one vmapped call",
               (), _out, (45, 300)),
    Experiment("smoothing_sweep", "the contact and spall-edge smoothing chosen on one group, "
               "reported on the others", (), _out, (110, 600)),
    Experiment("cwru_diagnosis", "diagnosis of the CWRU records: held-out groups, speed "
               "robustness, false alarms, simulated against measured", ("cwru",), _out_data,
               (205, 1400)),
    Experiment("identify_cwru", "identification: recovery without the inverse crime, "
               "identifiability, CWRU out of sample", ("cwru",), _out_data, (260, 2900)),
    Experiment("degradation_hi", "simulated degradation and health indicators ranked",
               (), _out, (80, 600)),
    Experiment("paris_rul", "Paris-law RUL on the tutorial data: NUTS, MH, sequential update",
               (), _out_data, (80, 300)),  # falls back to the shipped copy
    Experiment("femto_rul", "FEMTO/PRONOSTIA test bearings: the two-stage model against the "
               "baselines", (_FEMTO,), _femto, (400, 4500)),
    Experiment("ims_rul", "IMS test 2 bearing 1: the two-stage RUL with the FEMTO population",
               (_IMS, _FEMTO), _ims, (75, 900)),
    Experiment("rul_coverage", "coverage of the RUL intervals on histories of a known prior",
               (), _coverage, (100, 2400)),
)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What one experiment did: `status` is "ok", "failed", "skipped" or "cached" (done
    by an earlier run with the same `quick`)."""

    name: str
    status: str
    seconds: float
    reason: str = ""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("jaxbearing")
    except PackageNotFoundError:
        return "(not installed)"


def _commit() -> str:
    try:
        head = subprocess.run(["git", "-C", str(REPOSITORY), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(REPOSITORY), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "(no git)"
    if head.returncode != 0:
        return "(not a git checkout)"
    return head.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def _select(only: Sequence[str] | None) -> tuple[Experiment, ...]:
    if only is None:
        return EXPERIMENTS
    names = [e.name for e in EXPERIMENTS]
    unknown = [n for n in only if n not in names]
    if unknown:
        raise ValueError(f"no experiment {', '.join(map(repr, unknown))}; "
                         f"experiments: {', '.join(names)}")
    return tuple(e for e in EXPERIMENTS if e.name in only)


def _run_one(exp: Experiment, out: pathlib.Path, data: pathlib.Path, quick: bool,
             timeout: float | None, progress: bool, position: int,
             cancel: threading.Event) -> Outcome:
    folder = out / exp.name
    # A fresh folder: nothing of an earlier run (its tables, figures, an experiment's own
    # case cache sized for another mode) can leak into this one's report.
    if folder.is_dir():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    missing = [p for p in exp.needs if not (data / p).exists()]
    if missing:
        return Outcome(exp.name, "skipped", 0.0, f"data not found: {data / missing[0]}")
    if cancel.is_set():
        return Outcome(exp.name, "skipped", 0.0, "interrupted before it started")
    script = EXPERIMENTS_DIR / f"{exp.name}.py"
    command = [sys.executable, str(script), *exp.arguments(folder, data, quick)]
    env = dict(os.environ, PYTHONUNBUFFERED="1", JAXBEARING_DATA=str(data),
               MPLBACKEND="Agg")
    # JAX's persistent compilation cache, shared by the experiments of this run and the
    # next: a program compiled once (a diagnosis, a NUTS sampler) is read back instead of
    # compiled again. Simulations are not stored: equinox's runtime checks inside diffrax
    # are host callbacks, and JAX keeps no program that has one.
    env["JAX_COMPILATION_CACHE_DIR"] = str(_cache_dir(out))
    if quick:
        env["SMOKE_TEST"] = "1"
    else:
        env.pop("SMOKE_TEST", None)
    expected = exp.seconds[0 if quick else 1]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=round(expected), desc=f"{exp.name:<17}", unit="s", leave=True,
                   position=position, bar_format="{desc} {bar} {elapsed} (expected ~{total}s)")
    start = time.monotonic()
    with open(folder / "log.txt", "w") as log:
        log.write("$ " + " ".join(command) + "\n\n")
        log.flush()
        proc = subprocess.Popen(command, cwd=REPOSITORY, env=env, stdout=log,
                                stderr=subprocess.STDOUT)
        code, reason = None, ""
        while code is None:
            try:
                code = proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                if timeout is not None and time.monotonic() - start > timeout:
                    proc.kill()
                    proc.wait()
                    code, reason = -9, f"stopped after the time limit of {timeout:.0f} s"
                elif cancel.is_set():
                    proc.kill()
                    proc.wait()
                    code, reason = -9, "interrupted"
            if bar is not None:
                bar.n = min(round(time.monotonic() - start), bar.total)
                bar.refresh()
    seconds = time.monotonic() - start
    if bar is not None:
        bar.set_description_str(f"{exp.name:<17} {'ok' if code == 0 else 'FAILED'}")
        if code == 0:
            bar.n = bar.total
        bar.close()
    if code == 0:
        return Outcome(exp.name, "ok", seconds)
    if not reason:
        reason = (f"exit code {code}" if code > 0 else f"killed by signal {-code} (out of "
                  "memory, or an abort in a native library)")
    return Outcome(exp.name, "failed", seconds, reason)


def _cache_dir(out: pathlib.Path) -> pathlib.Path:
    """JAX's persistent compilation cache of the run: `$JAX_COMPILATION_CACHE_DIR` where
    set, else `out/.jax_cache`. JAX keys each entry on the program, the jax and jaxlib
    versions, the backend and the compiler flags, so an entry is only ever reused for the
    same program; programs with host callbacks (equinox's runtime checks, which every
    simulation carries; progress bars) are not stored."""
    return pathlib.Path(os.environ.get("JAX_COMPILATION_CACHE_DIR") or out / COMPILATION_CACHE)


def _load_results(folder: pathlib.Path) -> dict:
    results = {}
    for path in sorted(folder.glob("*.json")):
        if path.name == "status.json":
            continue
        try:
            results[path.stem] = json.loads(path.read_text())
        except (OSError, ValueError) as err:
            results[path.stem] = f"(unreadable: {err})"
    return results


def _json_safe(tree):
    """NaN and infinities as strings ("NaN", "Infinity"): results.json stays standard JSON."""
    if isinstance(tree, float) and not math.isfinite(tree):
        return str(tree).replace("nan", "NaN").replace("inf", "Infinity")
    if isinstance(tree, dict):
        return {k: _json_safe(v) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_json_safe(v) for v in tree]
    return tree


def _demote(markdown: str) -> str:
    """Headings two levels down, so that each experiment's report nests under its own."""
    lines, fence = [], False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fence = not fence
        lines.append("##" + line if (line.startswith("#") and not fence) else line)
    return "\n".join(lines)


def _scalars(tree, prefix="", depth=0) -> list[str]:
    """`key: value` lines for the numbers and strings at the top of a results tree (for
    the experiments that write JSON and no table)."""
    rows = []
    if isinstance(tree, dict) and depth < 2:
        for key, value in tree.items():
            name = f"{prefix}{key}"
            if isinstance(value, (int, float, str, bool)) and len(str(value)) < 80:
                rows.append(f"- `{name}`: {value}")
            elif isinstance(value, dict):
                rows += _scalars(value, name + ".", depth + 1)
    return rows


def _write_report(out: pathlib.Path, outcomes: list[Outcome], quick: bool, data: pathlib.Path,
                  started: str, seconds: float, jobs: int, cached_programs: int) -> None:
    import jax
    import numpyro

    from .._outputs import write_text

    settings = {
        "version": _version(), "commit": _commit(), "quick": quick, "data": str(data),
        "started": started, "seconds": round(seconds, 1), "jobs": jobs,
        "python": platform.python_version(),
        "jax": jax.__version__, "numpyro": numpyro.__version__,
        "platform": platform.platform(), "cpu_count": os.cpu_count(),
        "compilation_cache": str(_cache_dir(out)),
        "compilation_cache_entries_at_start": cached_programs,
    }
    md = [f"# jaxbearing: the study, {'quick (smoke sizes)' if quick else 'full'} run", "",
          f"jaxbearing {settings['version']}, commit {settings['commit']}, started "
          f"{started}, {seconds / 60:.1f} min in all on {os.cpu_count()} CPU cores, "
          f"{jobs} experiment(s) at a time; each experiment's time below is its own wall "
          f"time "
          f"(Python {settings['python']}, JAX {settings['jax']}, NumPyro "
          f"{settings['numpyro']}; {settings['platform']}). Data: `{data}`.", "",
          f"JAX's compilation cache `{settings['compilation_cache']}` held "
          f"{cached_programs} compiled programs at the start"
          + (": every program was compiled in this run." if cached_programs == 0 else
             " (a warm cache: the times leave out the compilations read back; delete the "
             "folder for a cold run)."), ""]
    if quick:
        md += ["**Quick run**: every experiment at its smoke size (`--quick`, "
               "`SMOKE_TEST=1`). Its numbers show that the pipeline runs end to end; they "
               "are not the study's results, which the README quotes from each "
               "experiment's own run at the options it states.", ""]
    md += ["| experiment | status | time | what it shows |", "|---|---|---|---|"]
    titles = {e.name: e.title for e in EXPERIMENTS}
    for o in outcomes:
        status = o.status + (f": {o.reason}" if o.reason else "")
        md.append(f"| [{o.name}](#{o.name}) | {status} | {o.seconds:.0f} s | "
                  f"{titles[o.name]} |")
    results = {"settings": settings, "experiments": {}}
    for o in outcomes:
        folder = out / o.name
        found = _load_results(folder) if o.status in ("ok", "cached") else {}
        results["experiments"][o.name] = {"status": o.status, "seconds": round(o.seconds, 1),
                                          "reason": o.reason, "results": found}
        md += ["", f"## {o.name}", "", f"*{titles[o.name]}* -- {o.status}"
               + (f" ({o.reason})" if o.reason else "") + f", {o.seconds:.0f} s.", ""]
        if o.status == "failed":
            tail = (folder / "log.txt").read_text(errors="replace").splitlines()[-30:]
            md += ["The end of its log (`" + f"{o.name}/log.txt" + "`):", "", "```",
                   *tail, "```"]
            continue
        if o.status == "skipped":
            continue
        tables = sorted(folder.glob("*.md"))
        for table in tables:
            md += [_demote(table.read_text()), ""]
        if not tables:
            md += _scalars(found) + [""]
        for figure in sorted(folder.glob("*.png")):
            md += [f"![{o.name}: {figure.stem}]({o.name}/{figure.name})", ""]
    write_text(out / "report.md", "\n".join(md) + "\n")
    write_text(out / "results.json", json.dumps(_json_safe(results), indent=1, default=float,
                                                allow_nan=False))


def reproduce(out, *, quick: bool = False, force: bool = False, data=None,
              only: Sequence[str] | None = None, timeout: float | None = None,
              jobs: int = 1, progress: bool = True) -> list[Outcome]:
    """Run the experiments (all, or those named in `only`) into `out` and write
    `out/report.md` and `out/results.json`; return what each did.

    - `quick`: smoke sizes (each script's `--quick` / `SMOKE_TEST=1`).
    - `force`: rerun experiments that an earlier run finished.
    - `data`: the data folder (default `$JAXBEARING_DATA`, else `../shared/data` beside
      the checkout); experiments whose data are missing are skipped.
    - `timeout`: seconds after which one experiment is stopped (reported as failed).
    - `jobs`: experiments run at a time, each its own process (default 1: an experiment
      keeps 2 cores busy; two at a time on 2 cores took twice as long each).
    """
    # Absolute: the experiments run from the repository root, not from here.
    out = pathlib.Path(out).resolve()
    data = pathlib.Path(DEFAULT_DATA if data is None else data).resolve()
    selected = _select(only)
    if not EXPERIMENTS_DIR.is_dir():
        raise ValueError(f"no experiments folder at {EXPERIMENTS_DIR}: reproduce runs the "
                         "scripts of a source checkout (git clone, then pip install -e .)")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if timeout is not None and not timeout > 0:
        raise ValueError(f"timeout must be positive, got {timeout}")
    if out.exists() and not out.is_dir():
        raise ValueError(f"out {out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    cache = _cache_dir(out)
    cached_programs = sum(1 for _ in cache.glob("*-cache")) if cache.is_dir() else 0
    start = time.monotonic()
    outcomes: dict[str, Outcome] = {}
    todo = []
    for exp in selected:
        status_file = out / exp.name / "status.json"
        if not force and status_file.exists():
            try:
                done = json.loads(status_file.read_text())
            except (OSError, ValueError):
                done = {}
            if (done.get("status") == "ok" and done.get("quick") == quick
                    and done.get("data") == str(data)):
                outcomes[exp.name] = Outcome(
                    exp.name, "cached", float(done.get("seconds", 0.0)),
                    f"done {done.get('finished', '')} at commit {done.get('commit', '?')}; "
                    "--force reruns")
                continue
        todo.append(exp)

    commit = _commit()
    cancel = threading.Event()

    def run(exp, position):
        from .._outputs import write_text

        try:
            outcome = _run_one(exp, out, data, quick, timeout, progress, position, cancel)
        except Exception as err:  # this experiment's failure, not the run's
            outcome = Outcome(exp.name, "failed", 0.0, f"{type(err).__name__}: {err}")
        try:
            write_text(out / exp.name / "status.json", json.dumps({
                "status": outcome.status, "seconds": round(outcome.seconds, 1),
                "reason": outcome.reason, "quick": quick, "data": str(data),
                "version": _version(), "commit": commit, "finished":
                datetime.datetime.now().astimezone().isoformat(timespec="seconds")}, indent=1))
        except (OSError, ValueError):
            pass  # the outcome still reaches the report
        return outcome

    # Each experiment is one process; `jobs` of them at a time.
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=jobs)
    try:
        futures = [pool.submit(run, exp, i % jobs) for i, exp in enumerate(todo)]
        for exp, future in zip(todo, futures):
            outcomes[exp.name] = future.result()
    except KeyboardInterrupt:  # stop the running experiments, start no other
        cancel.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()
    ordered = [outcomes[e.name] for e in selected]
    _write_report(out, ordered, quick, data, started, time.monotonic() - start, jobs,
                  cached_programs)
    return ordered
