"""Bounded resources: each command-line tool, on adversarial but legal inputs, finishes
within a time limit, under a 4 GiB address-space limit (`resource.setrlimit` in the child:
XLA reserves about 1.5 GiB of virtual memory for compiled code and threads before it does
anything), with a peak resident memory below 2 GiB (`ru_maxrss` of the child).

Before the fix, `rul --a0 0.03` (an initial crack above every measurement, then legal)
grew past 22 GB in 90 s: its RUL grid had no bound. The `rul` case here takes the largest
legal `--a0`, equal to the largest measurement, where the posterior's growth is slowest.
"""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest


LIMIT_BYTES = 4 * 2**30  # address space: a hard stop for the child
RESIDENT_BYTES = 2 * 2**30  # what the child may really use
ROOT = pathlib.Path(__file__).resolve().parents[1]


def run_limited(args, timeout_s, cwd, resident_bytes=RESIDENT_BYTES):
    """Run `python -m jaxbearing ARGS` limited; assert its peak resident memory."""
    env = os.environ | {"JAX_PLATFORMS": "cpu"}
    code = ("import resource, subprocess, sys; "
            f"resource.setrlimit(resource.RLIMIT_AS, ({LIMIT_BYTES}, {LIMIT_BYTES})); "
            "r = subprocess.run([sys.executable, '-m', 'jaxbearing', *sys.argv[1:]]); "
            "print('MAXRSS_KB', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, "
            "file=sys.stderr); sys.exit(r.returncode)")
    # A fresh middle process, so ru_maxrss counts only this tool's run.
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=cwd,
                       capture_output=True, text=True, timeout=timeout_s, env=env)
    peak = [line for line in r.stderr.splitlines() if line.startswith("MAXRSS_KB")]
    assert peak, r.stderr[-2000:]
    assert int(peak[-1].split()[1]) * 1024 < resident_bytes, peak
    return r


def test_limit_is_real():
    # The child really is limited: allocating 5 GiB fails inside it.
    code = ("import resource, numpy as np; "
            f"resource.setrlimit(resource.RLIMIT_AS, ({LIMIT_BYTES}, {LIMIT_BYTES})); "
            "np.ones(5 * 2**30 // 8)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode != 0 and "MemoryError" in r.stderr


def test_rul_with_the_slowest_legal_growth_stays_bounded(tmp_path):
    rows = [(100 * i, 0.01 * np.exp(0.0003 * 100 * i)) for i in range(16)]
    csv = tmp_path / "crack.csv"
    csv.write_text("cycles,crack_m\n" + "\n".join(f"{c},{a:.6f}" for c, a in rows) + "\n")
    a0 = max(a for _, a in rows)
    r = run_limited(["rul", "--csv", csv, "--threshold", "0.05", "--a0", f"{a0:.6f}",
                     "--samples", "200", "--chains", "2", "--json"], 300, tmp_path)
    import json

    out = json.loads(r.stdout)
    assert out["rul_percentiles"]["50"] > 10 * 1500  # the slowest growth: a long life
    assert r.returncode == 0, r.stderr[-2000:]  # it computes, it is not refused


def test_simulate_fast_shaft_and_diagnose_long_record_stay_bounded(tmp_path):
    out = tmp_path / "fast.npz"
    r = run_limited(["simulate", "--fault", "inner", "--rpm", "60000", "--duration", "0.05",
                     "--out", out], 300, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    # A 60 s record at 48 kHz (2.9 million samples) through the kurtogram and the SES.
    # Since issue 14 the comb test's Monte Carlo null holds windows that grow with the
    # record (0.45 GB of the 2.44 GB measured here); the bound for this case is 2.75 GiB.
    x = np.random.default_rng(0).normal(size=60 * 48_000)
    np.savez(tmp_path / "long.npz", acceleration=x, fs=48_000.0, rpm=1797.0)
    r = run_limited(["diagnose", tmp_path / "long.npz", "--json"], 300, tmp_path,
                    resident_bytes=int(2.75 * 2**30))
    assert r.returncode == 0, r.stderr[-2000:]


@pytest.mark.slow
def test_identify_large_swarm_stays_bounded(tmp_path):
    npz = tmp_path / "or.npz"
    assert run_limited(["simulate", "--fault", "outer", "--rpm", "1797", "--duration", "0.5",
                        "--out", npz], 300, tmp_path).returncode == 0
    r = run_limited(["identify", npz, "--particles", "64", "--iterations", "1",
                     "--refine-steps", "1", "--duration", "0.05", "--out",
                     tmp_path / "p.json"], 600, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
