# %% [markdown]
# # Simulated degradation, health-indicator ranking and the physics-linked indicator
#
# 1. Degradation: the CWRU 6205 drive-end bearing, default parameters, 1797 rpm, with an
#    outer-race spall growing from 0 to 3 mm (50 sizes; nominal depth = length / 30, the
#    ball's curvature caps it further), one vmapped batch per unit. Four units differ in
#    radial load (600, 900, 1200, 1500 N) and in their slip and sensor-noise draws
#    (0.05 g of white sensor noise, a healthy noise floor).
# 2. Health indicators: RMS, kurtosis, skewness, crest factor and peak-to-peak of each
#    signal, ranked by monotonicity, robustness (trend: centred 5-point moving average,
#    shrinking at the ends), trendability (Pearson with the spall size) and
#    prognosability (over the four units). Skewness is signed and crosses 0, so it is
#    shifted to start at 1 before robustness divides by it.
# 3. Physics-linked indicator, on a synthetic run to failure where the truth is known: the
#    spall grows by the Paris law (m = 3) from 0.2 mm; the measurement is the RMS the
#    simulation gives for that spall, normalised by the healthy level, with 3 % lognormal
#    noise. At 50, 65 and 80 % of life, NUTS predicts the RUL (a) through the
#    physics-linked map h(a) (the spall reaching the failure size: where simulated RMS
#    stops rising) and (b) the thesis's way, fitting the Paris law to the RMS itself as if
#    it were the crack size, with a failure threshold on RMS.
#
#     python experiments/degradation_hi.py --out out/degradation_hi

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
LOADS = (600.0, 900.0, 1200.0, 1500.0)
NOISE_G = 0.05
TRUE_M, A0, DSIGMA = 3.0, 2e-4, 1.0  # synthetic Paris law: spall (m), load amplitude 1


def degradation_units(key, n_sizes, duration):
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry)
    lengths = np.linspace(0.0, 3e-3, n_sizes)
    units = []
    for load, k in zip(LOADS, jax.random.split(key, len(LOADS))):
        op = jb.OperatingConditions.from_rpm(1797.0, load_n=load)
        units.append(jb.simulate_degradation(model, op, lengths, lengths / 30, kind="outer",
                                             duration=duration, fs=48_000.0, key=k,
                                             noise_std=NOISE_G * jb.G))
    return units


def synthetic_run(ind, n_fail, key, n_obs):
    """Inspection cycles, true spall and measured normalised RMS of a Paris-law run."""
    # Cycles to failure scale as 1 / C: this C puts the failure at n_fail.
    c_true = float(jb.paris_cycles_to(ind.failure_size, TRUE_M, 1.0, DSIGMA, A0)) / n_fail
    cycles = np.linspace(0.0, n_fail, n_obs + 1)[1:]
    a = np.asarray(jb.paris_crack(cycles, TRUE_M, c_true, DSIGMA, A0))
    h = np.asarray(ind(a)) * np.exp(0.03 * np.asarray(jax.random.normal(key, a.shape)))
    return cycles, a, h, c_true


def main(*, out=pathlib.Path("out/degradation_hi"), seed: int = 0, plot: bool = True) -> dict:
    jax.config.update("jax_enable_x64", True)
    out.mkdir(parents=True, exist_ok=True)
    keys = iter(jax.random.split(jax.random.key(seed), 32))
    n_sizes, duration = (9, 0.03) if SMOKE_TEST else (50, 0.1)
    draws, chains = (150, 2) if SMOKE_TEST else (1000, 4)
    units = degradation_units(next(keys), n_sizes, duration)
    names = list(units[0].features)
    size = units[0].length
    ranking = jb.rank_indicators(
        {n: [jb.shifted_to_one(u.features[n]) if n == "skewness" else u.features[n]
             for u in units] for n in names}, size)

    # Physics-linked indicator from the 900 N unit, normalised by its healthy level.
    unit = units[1]
    healthy = float(unit.features["rms"][0])
    ind = jb.PhysicsLinkedIndicator.from_degradation(unit, "rms", gain=1.0 / healthy)
    level = float(ind(ind.failure_size))
    n_fail = 1e6
    cycles, a_true, h, c_true = synthetic_run(ind, n_fail, next(keys), 25 if SMOKE_TEST
                                              else 60)
    # Priors off the truth: m by 0.3, the log growth rate at a0 by +0.5 (faster).
    rate = jb.ParisPriors(rate_at=A0).log_rate_of(TRUE_M, np.log(c_true), DSIGMA)
    physics_priors = jb.ParisPriors(m=(TRUE_M + 0.3, 0.5), log_c=(float(rate) + 0.5, 1.0),
                                    noise=(0.05, 0.03), rate_at=A0)
    sequential = []
    for fraction in ((0.8,) if SMOKE_TEST else (0.5, 0.65, 0.8)):
        k = int(np.searchsorted(cycles, fraction * n_fail, side="right"))
        now = float(cycles[k - 1])
        true_rul = n_fail - now
        row = {"fraction_of_life": fraction, "cycle": now, "true_rul": true_rul}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            post = jb.run_nuts(cycles[:k], h[:k], DSIGMA, key=next(keys), a0=A0,
                               priors=physics_priors, observe=ind, num_samples=draws,
                               num_warmup=draws, num_chains=chains)
            rul = jb.rul_samples(post.samples, now, ind.failure_size, DSIGMA, noise=False)
            # The thesis's way: the normalised RMS is the "crack"; threshold on it.
            fit = jb.fit_paris(cycles[:k], h[:k], DSIGMA, a0=None, m0=4.0, log_c0=-10.0)
            naive_priors = jb.ParisPriors(m=(fit["m"], 1.0), log_c=(fit["log_c"], 2.0),
                                          noise=physics_priors.noise,
                                          a0=(float(np.log(h[0])), 0.1))
            naive = jb.run_nuts(cycles[:k], h[:k], DSIGMA, key=next(keys), a0=None,
                                priors=naive_priors, num_samples=draws, num_warmup=draws,
                                num_chains=chains)
            rul_naive = jb.rul_samples(naive.samples, now, level, DSIGMA, noise=False)
        for label, r, p in (("physics_linked", rul, post), ("rms_as_crack", rul_naive, naive)):
            r = np.clip(r, 0.0, 10 * n_fail)
            pct = jb.percentiles(r)
            row[label] = {"rul_percentiles": pct,
                          "relative_accuracy": jb.relative_accuracy(true_rul, pct["50"]),
                          "alpha_lambda": jb.alpha_lambda(true_rul, r, alpha=0.2),
                          "m": p.summary["m"], "divergences": p.divergences}
        row["sampler_warnings"] = [str(w.message) for w in caught]
        sequential.append(row)

    result = {"ranking": ranking, "loads_n": LOADS, "noise_g": NOISE_G,
              "lengths_m": size.tolist(),
              "features": {n: [u.features[n].tolist() for u in units] for n in names},
              "all_ok": bool(all(np.all(u.ok) for u in units)),
              "physics_indicator": {"failure_size_m": ind.failure_size,
                                    "level_at_failure": level, "healthy_rms_g": healthy},
              "synthetic": {"m": TRUE_M, "c": c_true, "a0": A0, "n_fail": n_fail,
                            "sequential": sequential}}
    write_text(out / "degradation_hi.json", json.dumps(result, indent=2))
    lines = [jb.ranking_table(ranking), "",
             "| life | true RUL | physics-linked 5/50/95 % | RA | RMS-as-crack 5/50/95 % | RA |",
             "|---|---|---|---|---|---|"]
    for row in sequential:
        p, q = row["physics_linked"], row["rms_as_crack"]
        fmt = "/".join
        lines.append(
            f"| {row['fraction_of_life']:.2f} | {row['true_rul']:.0f} | "
            f"{fmt(f'{v:.0f}' for v in p['rul_percentiles'].values())} | "
            f"{p['relative_accuracy']:.2f} | "
            f"{fmt(f'{v:.0f}' for v in q['rul_percentiles'].values())} | "
            f"{q['relative_accuracy']:.2f} |")
    write_text(out / "degradation_hi.md", "\n".join(lines) + "\n")
    if plot:
        _plot(out, units, names, ranking, ind, cycles, h, sequential, n_fail)
    return result


def _plot(out, units, names, ranking, ind, cycles, h, sequential, n_fail):
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, n in zip(axes.flat, names):
        for u, load in zip(units, LOADS):
            ax.plot(u.length * 1e3, u.features[n], ".-", ms=3, lw=0.8, label=f"{load:.0f} N")
        ax.set(xlabel="spall length (mm)", title=n)
    axes[0, 0].legend(fontsize=7)
    ax = axes.flat[-1]
    crit = ["monotonicity", "robustness", "abs_trendability", "prognosability"]
    x = np.arange(len(ranking))
    for i, c in enumerate(crit):
        ax.bar(x + 0.2 * i - 0.3, [r[c] for r in ranking], 0.2, label=c)
    ax.set_xticks(x, [r["indicator"] for r in ranking], rotation=30, fontsize=7)
    ax.set(title="ranking (best left)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, out / "health_indicators.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    a = np.linspace(0, 3e-3, 300)
    axes[0].plot(a * 1e3, np.asarray(ind(a)), label="h(a), physics-linked map")
    axes[0].axvline(ind.failure_size * 1e3, color="k", ls=":", label="failure size")
    axes[0].set(xlabel="spall length (mm)", ylabel="RMS / healthy RMS")
    axes[0].legend(fontsize=7)
    ax = axes[1]
    fr = [r["fraction_of_life"] for r in sequential]
    ax.plot(fr, [r["true_rul"] for r in sequential], "k--", label="true RUL")
    for label, color in (("physics_linked", "C0"), ("rms_as_crack", "C3")):
        p = [r[label]["rul_percentiles"] for r in sequential]
        ax.errorbar(np.array(fr) + (0.005 if color == "C3" else 0), [q["50"] for q in p],
                    yerr=[[q["50"] - q["5"] for q in p], [q["95"] - q["50"] for q in p]],
                    fmt="o", color=color, capsize=3, label=label.replace("_", " "))
    ax.set(xlabel="fraction of life", ylabel="RUL (cycles)",
           title="synthetic run: median and 90 % interval")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "physics_linked_rul.png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description="Simulated degradation, health-indicator "
                                            "ranking and the physics-linked RUL.")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/degradation_hi"),
                   help="output folder (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed (default: %(default)s)")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument("--quick", action="store_true",
                   help="9 spall sizes of 0.03 s, one truncation, short chains (also "
                        "SMOKE_TEST=1)")
    a = p.parse_args()
    SMOKE_TEST = SMOKE_TEST or a.quick
    r = main(out=a.out, seed=a.seed, plot=not a.no_plot)
    print((a.out / "degradation_hi.md").read_text())
