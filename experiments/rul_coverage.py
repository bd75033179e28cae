# %% [markdown]
# # Calibration of the two-stage RUL: coverage on histories drawn from the prior
#
# If the model is right and the prior is the truth's distribution, the posterior's
# 5-95 % RUL interval must hold the true RUL 90 % of the time, and the true RUL's
# quantile in the posterior (its PIT) must be uniform. Each history: parameters drawn
# from a fixed prior (onset ~ 8000 s, propagation ~ 1000 s, rise, noise, its growth, the
# healthy level), one block every 100 s, Student-t noise as the model says, observed up
# to a time "now"; `jb.run_two_stage` with the same prior. How "now" is chosen is part
# of the data-generating process, so each design is analysed by the model of it:
#
# - `independent`: now uniform on 2000-14000 s, independent of the unit; units already
#   failed then are not observed (rejected). That is right censoring, the model's
#   default (`alive=True`): a machine monitored at a time of the operator's choosing.
# - `fraction`: now a fraction of the unit's life, uniform on 0.3-0.95 (how a benchmark
#   truncates run-to-failure records: FEMTO's test bearings, this experiment before
#   2026-12-22), analysed with `now_fraction=(0.3, 0.95)`, the likelihood of that cut.
# - `fraction-censored`: the same histories analysed as if now were independent: the
#   mismatch the 2026-12-18 run had (5-95 % coverage 0.825, every miss late).
#
# Reports per design the coverage of the 5-95 % and 25-75 % intervals, with binomial
# standard errors, and the calibration curve (nominal vs empirical level).
#
#     python experiments/rul_coverage.py --histories 200 --out out/rul_coverage
#
# `--quick` (or `SMOKE_TEST=1`): 6 histories of one design, short chains.

# %%
import argparse
import json
import os
import pathlib
import time

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
STEP = 100.0  # s between indicator values
LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
DESIGNS = ("independent", "fraction", "fraction-censored")
NOW_S = (2000.0, 14000.0)  # the independent design's range of "now"
FRACTION = (0.3, 0.95)  # the fraction design's range of now / life


def truth_prior() -> jb.TwoStagePrior:
    names = jb.Propagation().names
    mean = np.log([8000.0, 1000.0, 1.3, 0.06, 0.3])
    sd = np.array([0.5, 0.5, 0.25, 0.2, 0.3])
    return jb.TwoStagePrior(names, mean, np.diag(sd**2), beta=(0.0, 0.1))


def history(key, prior, design):
    """One unit: its parameters, its observations up to now, now; None when the design
    does not observe it (failed before an independent now, or fewer than 5 values)."""
    k1, k2, k3, k4, k5 = jax.random.split(key, 5)
    p = {k: float(v[0]) for k, v in prior.sample(k1, 1).items()}
    beta = prior.beta[0] + prior.beta[1] * float(jax.random.normal(k2))
    life = p["onset"] + p["duration"]
    if design == "independent":
        now = STEP * np.floor(float(jax.random.uniform(k3, minval=NOW_S[0],
                                                       maxval=NOW_S[1])) / STEP)
        if life <= now:
            return None
    else:
        now = float(jax.random.uniform(k3, minval=FRACTION[0], maxval=FRACTION[1])) * life
    t = np.arange(STEP, now + 1e-9, STEP)
    if t.size < 5:
        return None
    mean, u = jb.prognosis.latent_path(t, onset=p["onset"], duration=p["duration"],
                                       rise=p["rise"], beta=beta, m=2.0,
                                       propagation=jb.Propagation(), smoothing=STEP / 2)
    scale = p["noise"] * (1.0 + p["kappa"] * np.asarray(u))
    eps = np.asarray(jax.random.t(k4, jb.prognosis._two_stage.NU, t.shape))
    y = np.asarray(mean) + scale * eps
    return {"t": t, "h": np.exp(y), "now": now, "true_rul": life - now, "key": k5, **p}


def run_design(design, prior, keys, histories, draws, chains, target_accept,
               onset_cells=None):
    units = []
    while len(units) < histories:
        h = history(next(keys), prior, "independent" if design == "independent"
                    else "fraction")
        if h is not None:
            units.append(h)
    # Every history in one compiled program (jb.run_two_stage_batch), one NUTS run each.
    posts = jb.run_two_stage_batch(
        [h["t"] for h in units], [h["h"] for h in units], prior=prior,
        key=next(keys), nows=[h["now"] for h in units],
        num_samples=draws, num_warmup=draws, num_chains=chains, smoothing=STEP / 2,
        now_fraction=FRACTION if design == "fraction" else None, target_accept=target_accept,
        onset_cells=onset_cells)
    rows = []
    for h, post in zip(units, posts):
        r = post.rul
        rows.append({"true_rul": h["true_rul"], "now": h["now"],
                     "pit": float(np.mean(r < h["true_rul"])),
                     "q": {str(q): float(np.quantile(r, q)) for q in (0.05, 0.25, 0.75, 0.95)},
                     "divergences": post.divergences, "warnings": len(post.warnings)})
    pit = np.array([r["pit"] for r in rows])
    n = pit.size

    def share(lo, hi):
        inside = np.mean([r["q"][str(lo)] <= r["true_rul"] <= r["q"][str(hi)] for r in rows])
        late = np.mean([r["true_rul"] < r["q"][str(lo)] for r in rows])
        return {"coverage": float(inside), "nominal": hi - lo,
                "binomial_se": float(np.sqrt((hi - lo) * (1 - hi + lo) / n)),
                "truth_below_the_interval": float(late)}

    # Calibration curve: the share of truths inside the central interval of each level.
    curve = [{"level": lv, "empirical": float(np.mean(np.abs(pit - 0.5) <= lv / 2))}
             for lv in LEVELS]
    return {"histories": n, "interval_5_95": share(0.05, 0.95),
            "interval_25_75": share(0.25, 0.75), "calibration": curve,
            "with_divergences": int(sum(r["divergences"] > 0 for r in rows)), "rows": rows}


def main(*, histories: int = 200, draws: int = 300, chains: int = 4, seed: int = 0,
         out=pathlib.Path("out/rul_coverage"), quick: bool = SMOKE_TEST,
         designs=DESIGNS, target_accept: float = 0.99,
         onset_cells: int | None = None) -> dict:
    jax.config.update("jax_enable_x64", True)
    jb.prognosis.check_onset_cells(onset_cells)  # before any folder is made
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if quick:
        histories, draws, chains, designs = 6, 100, 2, designs[:1]
    jb.prognosis.check_nuts_settings(target_accept=target_accept, num_samples=draws,
                                     num_warmup=draws, num_chains=chains, max_tree_depth=8)
    if histories < 1:
        raise ValueError(f"--histories must be >= 1, got {histories}")
    unknown = sorted(set(designs) - set(DESIGNS))
    if unknown:
        raise ValueError(f"unknown designs {unknown}; choose from {DESIGNS}")
    prior = truth_prior()
    results, t0 = {}, time.perf_counter()
    for i, design in enumerate(designs):
        # The two fraction designs share their histories (the same keys).
        keys = iter(jax.random.split(jax.random.key(seed + (design == "independent")),
                                     8 * histories))
        start = time.perf_counter()
        results[design] = run_design(design, prior, keys, histories, draws, chains,
                                     target_accept, onset_cells)
        results[design]["seconds"] = time.perf_counter() - start
        write_text(out / "results.json", json.dumps(
            {"designs": results, "draws": draws, "chains": chains,
             "target_accept": target_accept, "onset_cells": onset_cells}, indent=2))
    summary = {"designs": results, "draws": draws, "chains": chains,
               "target_accept": target_accept, "onset_cells": onset_cells,
               "seconds": time.perf_counter() - t0}
    write_text(out / "results.json", json.dumps(summary, indent=2))
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], "k:", label="perfect calibration")
    n = min(r["histories"] for r in results.values())
    se = np.sqrt(np.array(LEVELS) * (1 - np.array(LEVELS)) / n)
    ax.fill_between(LEVELS, np.array(LEVELS) - 2 * se, np.array(LEVELS) + 2 * se,
                    color="0.85", label="+-2 binomial s.e.")
    for design, r in results.items():
        ax.plot(LEVELS, [c["empirical"] for c in r["calibration"]], "o-",
                label=f"{design} ({r['histories']})")
    ax.set(xlabel="nominal level of the central RUL interval",
           ylabel="share of true RULs inside", title="two-stage RUL calibration")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "calibration.png", dpi=110)
    plt.close(fig)
    return summary


if __name__ == "__main__":
    p = argparse.ArgumentParser(description="Coverage of the two-stage RUL intervals on "
                                            "histories drawn from the prior")
    p.add_argument("--histories", type=int, default=200,
                   help="synthetic histories (default: %(default)s)")
    p.add_argument("--samples", type=int, default=300,
                   help="NUTS draws (and warm-up) per chain (default: %(default)s)")
    p.add_argument("--chains", type=int, default=4, help="NUTS chains (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed (default: %(default)s)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/rul_coverage"),
                   help="output folder (default: %(default)s)")
    p.add_argument("--designs", nargs="+", choices=DESIGNS, default=list(DESIGNS),
                   help="how now is chosen, and the model of it (default: all)")
    p.add_argument("--target-accept", type=float, default=0.99,
                   help="NUTS target acceptance (default: %(default)s; at 0.9 most "
                        "histories diverged)")
    p.add_argument("--onset-cells", type=int, default=None,
                   help="the onset move of each history's fit (jb.run_two_stage_batch's "
                        "onset_cells, >= 8, e.g. 128; default: NUTS alone)")
    p.add_argument("--quick", action="store_true",
                   help="smoke size: 6 histories of the first design, 100 draws x 2 chains "
                        "(overrides --histories, --samples, --chains and --designs; also "
                        "SMOKE_TEST=1)")
    a = p.parse_args()
    s = main(histories=a.histories, draws=a.samples, chains=a.chains, seed=a.seed, out=a.out,
             quick=a.quick or SMOKE_TEST, designs=tuple(a.designs),
             target_accept=a.target_accept, onset_cells=a.onset_cells)
    print(json.dumps({d: {k: r[k] for k in ("histories", "interval_5_95", "interval_25_75",
                                            "with_divergences", "seconds")}
                      for d, r in s["designs"].items()}, indent=2))
