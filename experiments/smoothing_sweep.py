# %% [markdown]
# # How far the smoothed switches sit from the hard ones, over a 0-3 mm degradation sweep
#
# The smoothed spall edges have a fixed length along the surface (`EDGE_LENGTH /
# sharpness`), whatever the spall's size. This experiment measures RMS and kurtosis of the
# smoothed model against `Smoothing(hard=True)` (same step, same slip, no sensor noise)
# for outer- and inner-race spalls from 0.25 to 3 mm (nominal depth = length / 30, as in
# `degradation_hi.py`).
#
# Protocol: the edge length is chosen on one group (outer race, 900 N) and reported on the
# others (inner race; 600, 1200, 1500 N), which play no part in the choice. The goal
# (issue 10): within 1 % RMS and 5 % kurtosis at every size. Rule: the longest candidate
# edge (the smoothest, best for gradients) whose worst error on the tuning group is within
# 75 % of both tolerances, leaving a margin for the groups it has not seen. The library's
# `EDGE_LENGTH` is the edge this rule picked with the sigmoid edges of before 2026-12-23
# (candidates 2, 1 and 0.5 um: 2 um gave 0.74 % / 8.7 %, 1 um 0.36 % / 4.1 %, so
# 0.5 um). With the polynomial edges (2026-12-23) the rule picks 1 um (2 um: 0.49 % /
# 6.7 %, 1 um: 0.27 % / 3.1 %); the library keeps 0.5 um for now (README), so this
# script prints "NOT the same".
#
#     python experiments/smoothing_sweep.py --out out/smoothing_sweep [--quick]

# %%
import argparse
import json
import os
import pathlib

import jax
import numpy as np

import jaxbearing as jb
from jaxbearing._outputs import write_text


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
TUNE = ("outer", 900.0)
REPORT = [("outer", 600.0), ("outer", 1200.0), ("outer", 1500.0),
          ("inner", 600.0), ("inner", 900.0), ("inner", 1200.0), ("inner", 1500.0)]


def compare(kind, load, sharpness, lengths, duration, key):
    """Relative RMS and kurtosis differences (smoothed / hard - 1) per spall length."""
    geometry = jb.get_bearing("cwru-6205-de")
    op = jb.OperatingConditions.from_rpm(1797.0, load_n=load)
    out = {}
    for label, smoothing in (("smooth", jb.Smoothing(sharpness)),
                             ("hard", jb.Smoothing(hard=True))):
        model = jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry),
                                smoothing=smoothing)
        deg = jb.simulate_degradation(model, op, lengths, lengths / 30, kind=kind,
                                      duration=duration, fs=48_000.0, key=key)
        if not np.all(deg.ok):
            raise RuntimeError(f"{kind} {load} N {label}: failed runs {np.flatnonzero(~deg.ok)}")
        out[label] = deg.features
    rms = out["smooth"]["rms"] / out["hard"]["rms"] - 1
    kurt = out["smooth"]["kurtosis"] / out["hard"]["kurtosis"] - 1
    return rms, kurt


GOAL = {"rms": 0.01, "kurtosis": 0.05}
MARGIN = 0.75


def main(*, out=pathlib.Path("out/smoothing_sweep"), seed=0, quick=SMOKE_TEST,
         tune=(0.25, 0.5, 1.0)) -> dict:
    jax.config.update("jax_enable_x64", True)
    out.mkdir(parents=True, exist_ok=True)
    n, duration = (4, 0.02) if quick else (12, 0.1)
    lengths = np.linspace(0.25e-3, 3e-3, n)
    key = jax.random.key(seed)
    edge = jb.dynamics._switches.EDGE_LENGTH
    results = {"lengths_m": lengths.tolist(), "duration_s": duration, "tune": {},
               "report": {}, "edge_length_m_at_sharpness_1": edge}
    print(f"tuning group {TUNE}: edge length {edge:g} m / sharpness")
    chosen = None
    for s in sorted(tune):  # longest edge first
        rms, kurt = compare(*TUNE, s, lengths, duration, key)
        results["tune"][str(s)] = {"rms": rms.tolist(), "kurtosis": kurt.tolist()}
        print(f"  sharpness {s:g} (edge {edge / s * 1e6:.2f} um): max |dRMS| "
              f"{np.max(np.abs(rms)):.2%}, max |dkurtosis| {np.max(np.abs(kurt)):.2%}")
        if (np.max(np.abs(rms)) <= MARGIN * GOAL["rms"]
                and np.max(np.abs(kurt)) <= MARGIN * GOAL["kurtosis"]):
            chosen = s
            break
    if chosen is None:
        raise RuntimeError("no candidate edge meets the goal on the tuning group")
    results["chosen_sharpness"] = chosen
    results["chosen_edge_m"] = edge / chosen
    print(f"chosen: edge {edge / chosen * 1e6:.2f} um (sharpness {chosen:g}); the library "
          f"default is sharpness 1{' (the same)' if chosen == 1.0 else ' (NOT the same)'}")
    print("report groups at the chosen edge (not used for the choice):")
    for kind, load in REPORT:
        rms, kurt = compare(kind, load, chosen, lengths, duration, key)
        results["report"][f"{kind}_{load:g}"] = {"rms": rms.tolist(), "kurtosis": kurt.tolist()}
        print(f"  {kind:5s} {load:6.0f} N: max |dRMS| {np.max(np.abs(rms)):.2%}, "
              f"max |dkurtosis| {np.max(np.abs(kurt)):.2%}")
    worst_rms = max(np.max(np.abs(v["rms"])) for v in results["report"].values())
    worst_kurt = max(np.max(np.abs(v["kurtosis"])) for v in results["report"].values())
    results["report_worst"] = {"rms": float(worst_rms), "kurtosis": float(worst_kurt)}
    write_text(out / "results.json", json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[1] if __doc__ else None)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/smoothing_sweep"),
                        help="output folder (default: out/smoothing_sweep)")
    parser.add_argument("--seed", type=int, default=0, help="PRNG seed (default: 0)")
    parser.add_argument("--quick", action="store_true", default=SMOKE_TEST,
                        help="4 sizes of 0.02 s instead of 12 of 0.1 s (also SMOKE_TEST=1)")
    args = parser.parse_args()
    main(out=args.out, seed=args.seed, quick=args.quick)
