# %% [markdown]
# # Remaining useful life of IMS test 2, bearing 1 (outer-race failure)
#
# The same two-stage model as `femto_rul.py`, on another rig: NASA / IMS test 2 ran four
# Rexnord ZA-2115 bearings at 2000 rpm under 6000 lbf for 164 h, one snapshot every 10
# min, until bearing 1's outer race failed (the end of the test). At several points
# before the end, bearing 1's RMS up to that point predicts its RUL; the actual RUL is
# the time left to the end of the test.
#
# Prior. The dimensionless parts of the FEMTO population predictive (the rise to
# failure, the noise and its growth, in log-indicator units; an unseen condition) carry
# over. Times do not: FEMTO's lives are hours at 1500-1800 rpm, IMS's days. The onset
# and propagation times get priors shaped like the population model's hyperprior, with
# the unit's current age in place of the unknown median life: ln(onset) ~ N(ln(age), 1),
# ln(propagation) ~ N(ln(0.1 age), 1.5^2). This ties the prior to the age: the truncation
# points are fractions of the true life, so the prior alone already says something; the
# prior-only RUL (with the unit alive now) is reported beside each prediction. The noise
# level of a log indicator depends on the block size and the rig; it carries over only as
# a prior. Nothing after each truncation point is used.
#
#     python experiments/ims_rul.py --out out/ims_rul
#
# `--quick` (or `SMOKE_TEST=1`): two truncation points, few samples.

# %%
import argparse
import json
import os
import pathlib
import warnings

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
DATA = pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data"))
IMS = DATA / "run_to_failure/ims_nasa_test2_features"
FEMTO = DATA / "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv"
BLOCK = 6  # snapshots per indicator value (1 h)
FRACTIONS = (0.6, 0.7, 0.8, 0.9, 0.95)
ONSET_CELLS = 128  # the onset move of the fits, as femto_rul.py's (chosen there)


def ims_indicator(table, stop_h=None):
    """(time h, normalised hourly RMS of bearing 1), up to `stop_h`."""
    t = (table["time"] - table["time"][0]).astype(float) / 3600.0
    keep = t <= (np.inf if stop_h is None else stop_h)
    tb, x = jb.block_average(table["Bearing1_RMS"][keep], t[keep], BLOCK, align="end")
    h, _ = jb.normalise_to_healthy(x)
    return tb, h, float(t[keep][-1])


def femto_module():
    """experiments/femto_rul.py, loaded beside this script (its population fit and
    SAMPLERS)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "femto_rul", pathlib.Path(__file__).with_name("femto_rul.py"))
    femto = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(femto)
    return femto


def femto_prior(features, propagation, key, cfg):
    """The FEMTO population predictive (unseen condition), in seconds."""
    femto = femto_module()
    learning, _ = jb.femto_split(jb.load_femto_features(features))
    k1, k2 = jax.random.split(key)
    pop, notes = femto.fit_population(learning, propagation, k1, cfg)
    return pop.prior_for(None, key=k2), notes


def rig_prior(femto: jb.TwoStagePrior, age: float) -> jb.TwoStagePrior:
    """`femto`'s dimensionless coordinates, the time coordinates from the unit's age."""
    names = femto.names
    mean, cov = femto.mean.copy(), femto.cov.copy()
    times = [names.index("log_onset"), names.index("log_duration")]
    cov[times, :] = 0.0
    cov[:, times] = 0.0
    mean[times] = [np.log(age), np.log(0.1 * age)]
    cov[times, times] = [1.0, 1.5**2]
    return jb.TwoStagePrior(names, mean, cov, femto.beta)


def main(*, ims=IMS, features=FEMTO, out=pathlib.Path("out/ims_rul"), seed: int = 0,
         draws: int = 500, chains: int = 4, propagation: str = "exponential",
         quick: bool = SMOKE_TEST, plot: bool = True, target_accept: float = 0.99,
         population_sampler: str = "gibbs",
         onset_cells: int | None = ONSET_CELLS) -> dict:
    jax.config.update("jax_enable_x64", True)
    samplers = tuple(femto_module().SAMPLERS)
    if population_sampler not in samplers:  # before any folder is made
        raise ValueError(f"population_sampler must be one of {samplers}, got "
                         f"{population_sampler!r}")
    jb.prognosis.check_onset_cells(onset_cells)
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fractions = FRACTIONS
    # depth: the FEMTO population fit's tree depth; unit_depth: the bearing's fits, as
    # femto_rul.py's (10, NumPyro's default; 8 before 2026-12-25)
    cfg = {"draws": draws, "chains": chains, "depth": 8, "unit_depth": 10,
           "target_accept": target_accept, "population_sampler": population_sampler,
           "onset_cells": onset_cells}

    jb.prognosis.check_nuts_settings(target_accept=target_accept, num_samples=draws,
                                     num_warmup=draws, num_chains=chains,
                                     max_tree_depth=cfg["depth"])
    if quick:
        cfg.update(draws=100, chains=2, depth=6, unit_depth=6)
        fractions = (0.8, 0.95)
    keys = iter(jax.random.split(jax.random.key(seed), 64))
    table = jb.load_ims_features(ims)
    t_all, h_all, end = ims_indicator(table)
    femto, notes = femto_prior(features, propagation, next(keys), cfg)
    rows = []
    posts = {}
    for frac in fractions:
        t, h, now = ims_indicator(table, frac * end)
        prior = rig_prior(femto, now)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RuntimeWarning)
            post = jb.run_two_stage(t, h, now=now, prior=prior, key=next(keys),
                                    propagation=jb.Propagation(propagation),
                                    num_samples=cfg["draws"], num_warmup=cfg["draws"],
                                    num_chains=cfg["chains"],
                                    max_tree_depth=cfg["unit_depth"],
                                    target_accept=cfg["target_accept"],
                                    onset_cells=onset_cells)
        pct = jb.percentiles(post.rul)
        actual = end - now
        draws = prior.sample(next(keys), 20_000)
        failure = draws["onset"] + draws["duration"]
        prior_rul = failure[failure > now] - now  # the prior alone, the unit alive now
        point = jb.phm2012_point_estimate(post.rul)
        rows.append({"fraction": frac, "now_h": now, "actual_rul_h": actual,
                     "rul_h": point, "rul_5_h": pct["5"], "rul_median_h": pct["50"],
                     "rul_95_h": pct["95"], "inside_5_95": pct["5"] <= actual <= pct["95"],
                     "relative_accuracy_median": jb.relative_accuracy(actual, pct["50"]),
                     "p_onset_passed": float(np.mean(post.samples["onset"] < now)),
                     "prior_only_rul_median_h": float(np.median(prior_rul)),
                     "sampler_warnings": [str(w.message) for w in caught]})
        posts[frac] = post
    score = jb.phm2012_score([r["actual_rul_h"] for r in rows], [r["rul_h"] for r in rows])
    summary = {"rows": rows, "end_of_test_h": end, "phm_score": score["score"],
               "propagation": propagation, "femto_population_warnings": notes,
               "prior_dimensionless": {n: v for n, v in femto.summary().items()
                                       if n not in ("log_onset", "log_duration")},
               "settings": cfg}
    write_text(out / "results.json", json.dumps(summary, indent=2, default=float))
    lines = ["| truncation (h) | actual RUL (h) | RUL 5 % | median | 95 % | point | "
             "P(onset passed) | prior-only median |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['now_h']:.1f} | {r['actual_rul_h']:.1f} | {r['rul_5_h']:.1f} | "
                     f"{r['rul_median_h']:.1f} | {r['rul_95_h']:.1f} | {r['rul_h']:.1f} | "
                     f"{r['p_onset_passed']:.2f} | {r['prior_only_rul_median_h']:.1f} |")
    lines.append(f"\nPHM 2012 score of the points: {score['score']:.3f}")
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    if plot:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(t_all, h_all, ".", ms=3, color="0.5", label="bearing 1 RMS / healthy (1 h)")
        for r in rows:
            ax.errorbar(r["now_h"], r["rul_median_h"], yerr=[[r["rul_median_h"] - r["rul_5_h"]],
                        [r["rul_95_h"] - r["rul_median_h"]]], fmt="o", ms=3, color="C0",
                        capsize=2)
        ax.plot([r["now_h"] for r in rows], [r["actual_rul_h"] for r in rows], "r--",
                label="actual RUL (h)")
        ax.plot([], [], "o", color="C0", label="predicted RUL (h): median, 5-95 %")
        ax.set(xlabel="test time (h)", ylabel="RUL (h); RMS ratio", yscale="log",
               title="IMS test 2, bearing 1")
        ax.legend(fontsize=7)
        fig.tight_layout()
        save_figure(fig, out / "ims_rul.png", dpi=110)
        plt.close(fig)
    return summary


if __name__ == "__main__":
    p = argparse.ArgumentParser(description="RUL of IMS test 2 bearing 1 with the "
                                            "two-stage model, its prior from the FEMTO "
                                            "learning bearings. Data from $JAXBEARING_DATA "
                                            "(default ../shared/data).")
    p.add_argument("--ims", type=pathlib.Path, default=IMS,
                   help="folder of the IMS test 2 Day_*.csv tables (default: %(default)s)")
    p.add_argument("--features", type=pathlib.Path, default=FEMTO,
                   help="FEMTO feature table, for the population prior (default: %(default)s)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/ims_rul"),
                   help="output folder (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed (default: %(default)s)")
    p.add_argument("--samples", type=int, default=500,
                   help="NUTS draws (and warm-up steps) per chain (default: %(default)s)")
    p.add_argument("--chains", type=int, default=4, help="NUTS chains (default: %(default)s)")
    p.add_argument("--propagation", choices=("exponential", "paris"), default="exponential",
                   help="shape of the rise (default: %(default)s)")
    p.add_argument("--target-accept", type=float, default=0.99,
                   help="NUTS target acceptance of the bearing's fits (default: "
                        "%(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="smoke size: 2 truncation points, 100 draws x 2 chains (overrides "
                        "--samples and --chains; also SMOKE_TEST=1)")
    p.add_argument("--population-sampler", choices=tuple(femto_module().SAMPLERS),
                   default="gibbs",
                   help="the FEMTO population fit's sampler (femto_rul.py's SAMPLERS; nuts: "
                        "the README's IMS result of 2026-12-24)")
    femto_module().add_onset_options(p)
    a = p.parse_args()
    s = main(ims=a.ims, features=a.features, out=a.out, seed=a.seed, draws=a.samples,
             chains=a.chains, propagation=a.propagation, quick=a.quick or SMOKE_TEST,
             target_accept=a.target_accept, population_sampler=a.population_sampler,
             onset_cells=None if a.no_onset_move else a.onset_cells)
    print(json.dumps({k: s[k] for k in ("phm_score", "rows")}, indent=2, default=float))
