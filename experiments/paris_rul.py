# %% [markdown]
# # Paris-law prognosis on the tutorial data: NUTS posterior, RUL, sequential update, and
# the tutorial's own Metropolis-Hastings
#
# On `shared/data/paris_tutorial/` (An, Kim & Choi): posteriors of m and ln C (and a0 when
# inferred), the predicted degradation path with its 90 % band, and the RUL percentiles at
# 1500 cycles. It also gives the RUL at each inspection cycle (sequential update) with
# alpha-lambda and relative accuracy against the known truth. The tutorial's random-walk
# MH (5000 samples after 20 % burn-in) runs on the same data, compared by percentiles and
# effective samples per second.
#
#     python experiments/paris_rul.py --out out/paris_rul

# %%
import argparse
import json
import os
import pathlib

import jax
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from numpyro.diagnostics import effective_sample_size  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
TRUE = {"m": 3.8, "c": 1.5e-10, "s": 1e-3}
DSIGMA, A0, THRESHOLD = 75.0, 0.01, 0.05


def predicted_paths(samples, grid, key):
    """Noisy predicted paths (the tutorial's prediction interval), one per sample."""
    m, c, s, a0 = (np.asarray(samples[k]) for k in ("m", "log_c", "s", "a0"))
    a = np.asarray(jb.paris_crack(grid[None, :], m[:, None], np.exp(c)[:, None], DSIGMA,
                                  a0[:, None]))
    a = np.where(np.isfinite(a), a, np.nan)
    zeta = np.sqrt(np.log1p((s[:, None] / a) ** 2))
    z = np.asarray(jax.random.normal(key, a.shape))
    return np.exp(np.log(a) - zeta**2 / 2 + zeta * z)


def main(*, data=pathlib.Path("../shared/data"), out=pathlib.Path("out/paris_rul"),
         seed: int = 0, plot: bool = True) -> dict:
    jax.config.update("jax_enable_x64", True)
    out.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(data) / "paris_tutorial" / "crack_measurements.csv"
    if not path.is_file():  # the same 16 measurements ship inside the package
        print(f"{path} not found: using the shipped copy, {jb.example_path('paris')}")
        path = jb.example_path("paris")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    cycles, crack = table[:, 0], table[:, 1]
    draws, chains = (200, 2) if SMOKE_TEST else (1000, 4)
    keys = iter(jax.random.split(jax.random.key(seed), 64))
    true_eol = float(jb.paris_cycles_to(THRESHOLD, TRUE["m"], TRUE["c"], DSIGMA, A0))
    now = float(cycles[-1])

    post = jb.run_nuts(cycles, crack, DSIGMA, key=next(keys), num_samples=draws,
                       num_warmup=draws, num_chains=chains, time_compiled=True)
    rul = jb.rul_samples(post.samples, now, THRESHOLD, DSIGMA, key=next(keys))
    post_a0 = jb.run_nuts(cycles, crack, DSIGMA, key=next(keys), a0=None, num_samples=draws,
                          num_warmup=draws, num_chains=chains)
    rul_a0 = jb.rul_samples(post_a0.samples, now, THRESHOLD, DSIGMA, key=next(keys))
    grid = np.arange(0.0, 3600.0, 100.0)
    paths = predicted_paths(post.samples, grid, next(keys))
    band = {"5": np.nanpercentile(paths, 5, axis=0), "50": np.nanpercentile(paths, 50, axis=0),
            "95": np.nanpercentile(paths, 95, axis=0)}

    # Sequential update: the RUL at each inspection.
    sequential = []
    start = 4 if not SMOKE_TEST else 14
    for k in range(start, cycles.size + 1):
        p = jb.run_nuts(cycles[:k], crack[:k], DSIGMA, key=next(keys), num_samples=draws,
                        num_warmup=draws, num_chains=chains)
        r = jb.rul_samples(p.samples, float(cycles[k - 1]), THRESHOLD, DSIGMA, key=next(keys))
        r = r[np.isfinite(r)]
        true_r = true_eol - float(cycles[k - 1])
        pct = jb.percentiles(r)
        sequential.append({"cycle": float(cycles[k - 1]), "true_rul": true_r, **{
            f"rul_{q}": v for q, v in pct.items()},
            "relative_accuracy": jb.relative_accuracy(true_r, pct["50"]),
            "alpha_lambda": jb.alpha_lambda(true_r, r, alpha=0.2, beta=0.5),
            "divergences": p.divergences, "warnings": p.warnings})

    # The tutorial's method: random-walk MH, 5000 samples after 20 % burn-in.
    import time

    mh_samples = 500 if SMOKE_TEST else 5000
    t0 = time.perf_counter()
    jb.paris_mh(cycles, crack, DSIGMA, key=next(keys), num_samples=mh_samples)
    mh_with_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    mh, acceptance = jb.paris_mh(cycles, crack, DSIGMA, key=next(keys), num_samples=mh_samples)
    mh_seconds = time.perf_counter() - t0
    rul_mh = jb.rul_samples(mh, now, THRESHOLD, DSIGMA, key=next(keys))

    def ess(x, by_chain):
        return float(effective_sample_size(np.asarray(x).reshape(by_chain, -1)))

    comparison = {}
    for name in ("m", "log_c"):
        comparison[name] = {
            "nuts": {"mean": post.summary[name]["mean"], "std": post.summary[name]["std"],
                     "5": post.summary[name]["5.0%"], "95": post.summary[name]["95.0%"],
                     "ess": post.summary[name]["n_eff"],
                     "ess_per_s": post.summary[name]["n_eff"] / post.seconds},
            "mh": {"mean": float(np.mean(mh[name])), "std": float(np.std(mh[name])),
                   "5": float(np.percentile(mh[name], 5)),
                   "95": float(np.percentile(mh[name], 95)),
                   "ess": ess(mh[name], 1), "ess_per_s": ess(mh[name], 1) / mh_seconds},
        }
    result = {
        "true": {"m": TRUE["m"], "log_c": float(np.log(TRUE["c"])), "eol": true_eol,
                 "rul_at_1500": true_eol - now},
        "nuts": {"summary": post.summary, "divergences": post.divergences,
                 "warnings": post.warnings, "seconds": post.seconds,
                 "seconds_with_compile": post.seconds_with_compile,
                 "rul_percentiles": jb.percentiles(rul[np.isfinite(rul)])},
        "nuts_infer_a0": {"summary": post_a0.summary, "divergences": post_a0.divergences,
                          "rul_percentiles": jb.percentiles(rul_a0[np.isfinite(rul_a0)])},
        "mh": {"acceptance": acceptance, "seconds": mh_seconds,
               "seconds_with_compile": mh_with_compile, "samples": mh_samples,
               "rul_percentiles": jb.percentiles(rul_mh[np.isfinite(rul_mh)])},
        "comparison": comparison,
        "sequential": sequential,
        "path_band": {k: v.tolist() for k, v in band.items()}, "grid": grid.tolist(),
    }
    write_text(out / "results.json", json.dumps(result, indent=2, default=float))
    md = [f"True RUL at 1500 cycles: {true_eol - now:.0f} cycles (m 3.8, C 1.5e-10).", "",
          "| method | RUL 5 % | RUL 50 % | RUL 95 % | m (mean +- std) | ln C (mean +- std) | "
          "ESS m | ESS/s m |", "|---|---|---|---|---|---|---|---|"]
    rows = [("NUTS, a0 fixed", result["nuts"]["rul_percentiles"], comparison["m"]["nuts"],
             comparison["log_c"]["nuts"]),
            ("MH (tutorial)", result["mh"]["rul_percentiles"], comparison["m"]["mh"],
             comparison["log_c"]["mh"])]
    for name, pct, m, lc in rows:
        md.append(f"| {name} | {pct['5']:.0f} | {pct['50']:.0f} | {pct['95']:.0f} | "
                  f"{m['mean']:.3f} +- {m['std']:.3f} | {lc['mean']:.2f} +- {lc['std']:.2f} | "
                  f"{m['ess']:.0f} | {m['ess_per_s']:.0f} |")
    pa = result["nuts_infer_a0"]["rul_percentiles"]
    md.append(f"| NUTS, a0 inferred | {pa['5']:.0f} | {pa['50']:.0f} | {pa['95']:.0f} | "
              f"{post_a0.summary['m']['mean']:.3f} +- {post_a0.summary['m']['std']:.3f} | "
              f"{post_a0.summary['log_c']['mean']:.2f} +- {post_a0.summary['log_c']['std']:.2f}"
              f" | {post_a0.summary['m']['n_eff']:.0f} | - |")
    md += ["", f"NUTS: {post.seconds:.2f} s sampling ({post.seconds_with_compile:.2f} s with "
           f"compilation), {post.divergences} divergences. MH: {mh_seconds:.2f} s "
           f"({mh_with_compile:.2f} s with compilation), acceptance {acceptance:.2f}.", "",
           "| cycle | true RUL | RUL 5 / 50 / 95 % | RA | alpha-lambda mass (alpha 0.2) |",
           "|---|---|---|---|---|"]
    for r in sequential:
        md.append(f"| {r['cycle']:.0f} | {r['true_rul']:.0f} | {r['rul_5']:.0f} / "
                  f"{r['rul_50']:.0f} / {r['rul_95']:.0f} | {r['relative_accuracy']:.3f} | "
                  f"{r['alpha_lambda']['probability_mass']:.2f} |")
    write_text(out / "results.md", "\n".join(md) + "\n")

    if plot:
        fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
        ax = axes[0, 0]
        ax.hist(post.samples["m"], 50, density=True, alpha=0.6, label="NUTS")
        ax.hist(mh["m"], 50, density=True, alpha=0.5, label="MH (tutorial)")
        ax.axvline(TRUE["m"], color="k", ls="--", label="true 3.8")
        ax.set_xlabel("m")
        ax.legend(fontsize=8)
        ax = axes[0, 1]
        ax.hist(post.samples["log_c"], 50, density=True, alpha=0.6, label="NUTS")
        ax.hist(mh["log_c"], 50, density=True, alpha=0.5, label="MH (tutorial)")
        ax.axvline(np.log(TRUE["c"]), color="k", ls="--", label="true ln 1.5e-10")
        ax.set_xlabel("ln C")
        ax.legend(fontsize=8)
        ax = axes[1, 0]
        ax.fill_between(grid, band["5"], band["95"], alpha=0.3, label="90 % prediction")
        ax.plot(grid, band["50"], label="median")
        ax.plot(grid, np.asarray(jb.paris_crack(grid, TRUE["m"], TRUE["c"], DSIGMA, A0)), "k--",
                label="true")
        ax.plot(cycles, crack, "o", color="tab:red", label="measurements")
        ax.axhline(THRESHOLD, color="0.4", ls=":", label="threshold")
        ax.set_ylim(0, 0.08)
        ax.set_xlabel("cycles")
        ax.set_ylabel("crack (m)")
        ax.legend(fontsize=8)
        ax = axes[1, 1]
        c = np.array([r["cycle"] for r in sequential])
        ax.fill_between(c, [r["rul_5"] for r in sequential], [r["rul_95"] for r in sequential],
                        alpha=0.3, label="RUL 90 % interval")
        ax.plot(c, [r["rul_50"] for r in sequential], "o-", label="RUL median")
        tr = np.array([r["true_rul"] for r in sequential])
        ax.plot(c, tr, "k--", label="true RUL")
        ax.fill_between(c, 0.8 * tr, 1.2 * tr, color="k", alpha=0.08, label="+-20 % (alpha)")
        ax.set_xlabel("inspection cycle")
        ax.set_ylabel("RUL (cycles)")
        ax.legend(fontsize=8)
        save_figure(fig, out / "paris_rul.png", dpi=100)
        plt.close(fig)
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(description="Paris-law RUL on the tutorial data.")
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")),
                    help="data folder holding paris_tutorial/ (default: $JAXBEARING_DATA or "
                         "../shared/data)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/paris_rul"),
                    help="output folder (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="PRNG seed (default: %(default)s)")
    ap.add_argument("--quick", action="store_true",
                    help="short chains, the last three inspections only (also SMOKE_TEST=1)")
    a = ap.parse_args()
    SMOKE_TEST = SMOKE_TEST or a.quick
    main(data=a.data, out=a.out, seed=a.seed)
    print((a.out / "results.md").read_text())
