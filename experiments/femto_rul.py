# %% [markdown]
# # Remaining useful life of the 11 FEMTO / PRONOSTIA test bearings (IEEE PHM 2012)
#
# The challenge's task: from the six learning bearings (run to failure) and each test
# bearing's data up to its truncation point, predict the test bearing's RUL in seconds.
#
# 1. Health indicators. Time features of every snapshot, averaged over blocks of 10
#    snapshots (100 s) and normalised by the bearing's healthy level (median of the first
#    half of the data it has), ranked on the learning bearings by monotonicity,
#    robustness, trendability and prognosability. RMS (horizontal) is used, as in the
#    thesis, since the bearing physics links it to the spall size.
# 2. Physics-linked indicator. The FEMTO bearing (13 balls of 3.5 mm, pitch 25.6 mm) is
#    simulated with an outer-race spall growing 0 -> 3 mm (one vmapped batch); the
#    simulated RMS against spall length, up to its peak (the failure size), is the map
#    g(a). The measured, normalised RMS is h(a) = sqrt(1 + (gamma g(a))^2), with gamma
#    set so that h(failure size) is the learning bearings' median indicator at failure.
# 3. Priors. The Paris law grows the spall from a0 = 10 um; cycles are shaft revolutions,
#    dsigma the radial load in kN. Each learning bearing is fitted by least squares
#    (optimistix LM). The priors of m and of the log growth rate at a0 (in place of ln C,
#    with which m is strongly correlated) are Normals of their median and scaled MAD; the
#    noise prior comes from the learning bearings' block scatter.
# 4. Prediction. For each test bearing, NUTS (NumPyro) on its blocks up to truncation; the
#    RUL is, per posterior sample, the time for the spall to reach the failure size
#    (exact crossing), 0 if already past it, converted to seconds. `rul_s` is the point
#    that maximises the expected challenge score under that distribution (the Bayes
#    action: late errors cost more, so it sits below the median); `rul_5_s`, `rul_95_s`
#    are the 5th and 95th percentiles. Scored with the challenge's score (higher is
#    better; 1 is perfect); the score of the posterior median is reported beside it.
#
#     python experiments/femto_rul.py --features \
#         ../shared/data/run_to_failure/femto_pronostia/features/femto_snapshot_features.csv \
#         --out out/femto_rul/results.json
#
# `SMOKE_TEST=1` shrinks the simulation, the samples and the set of test bearings.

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
BLOCK = 10  # snapshots per indicator value (100 s)
A0 = 1e-5  # m: initial spall of the Paris law
HORIZON_S = 100_000.0  # RULs are capped here (3.6x the longest learning life)
FEATURES = ("h_rms_g", "v_rms_g", "h_kurtosis", "h_crest_factor", "h_skewness", "h_p2p_g")
DEFAULT_CSV = pathlib.Path(
    "../shared/data/run_to_failure/femto_pronostia/features/femto_snapshot_features.csv")


def indicator(cols, column="h_rms_g"):
    """(time s, normalised block-mean indicator) of one bearing."""
    t, x = jb.block_average(cols[column], cols["t_elapsed_nominal_s"], BLOCK)
    if column.endswith("_skewness"):
        x = jb.shifted_to_one(x)  # signed, near 0: robustness divides by it
    h, _ = jb.normalise_to_healthy(x)
    return t, h


def operating(cols):
    rpm, load = float(cols["speed_rpm"][0]), float(cols["load_N"][0])
    return rpm, load / 1000.0  # revolutions per minute; dsigma: the load in kN


def physics_indicator(key, smoke):
    """Simulated RMS of the FEMTO bearing against outer-race spall length."""
    geometry = jb.get_bearing("femto-pronostia")
    # The default 15 kHz resonator lies above FEMTO's 12.8 kHz Nyquist frequency.
    params = jb.ModelParameters.for_bearing(geometry).with_resonance(6000.0)
    model = jb.BearingModel(geometry, params)
    op = jb.OperatingConditions.from_rpm(1800.0, load_n=4000.0)
    lengths = np.linspace(0.0, 3e-3, 9 if smoke else 50)
    deg = jb.simulate_degradation(model, op, lengths, lengths / 30, kind="outer",
                                  duration=0.02 if smoke else 0.1, fs=jb.FEMTO_FS, key=key)
    return deg, jb.PhysicsLinkedIndicator.from_degradation(deg, "rms")


def fit_learning(learning, series, ind):
    """Least-squares Paris fit (m, ln C) of each learning bearing's indicator `(t, h)`
    in `series` (same order as `learning`) through `ind`."""
    fits = {}
    for (name, cols), (t, h) in zip(learning.items(), series):
        rpm, dsigma = operating(cols)
        cycles = t * rpm / 60.0
        best = None
        for m0 in (2.5, 4.0, 6.0):
            f = jb.fit_paris(cycles, h, dsigma, a0=A0, m0=m0, log_c0=-10.0, observe=ind)
            pred = ind(jb.paris_crack(cycles, f["m"], np.exp(f["log_c"]), dsigma, A0))
            sse = float(np.sum((np.log(np.asarray(pred)) - np.log(h)) ** 2))
            if np.isfinite(sse) and (best is None or sse < best[0]):
                best = (sse, f)
        sse, f = best
        resid = np.diff(h[: h.size // 2])
        fits[name] = {"m": f["m"], "log_c": f["log_c"], "dsigma": dsigma, "sse_log": sse,
                      "noise": float(np.std(resid) / np.sqrt(2)), "life_s": float(t[-1])}
    return fits


def robust_normal(values, floor):
    v = np.asarray(values)
    med = float(np.median(v))
    return med, max(float(1.4826 * np.median(np.abs(v - med))), floor)


def main(*, features=DEFAULT_CSV, out=pathlib.Path("out/femto_rul/results.json"),
         seed: int = 0, draws: int = 1000, chains: int = 4, bearings=None,
         plot: bool = True) -> dict:
    jax.config.update("jax_enable_x64", True)
    out = pathlib.Path(out)
    folder = out.parent
    folder.mkdir(parents=True, exist_ok=True)
    if SMOKE_TEST:
        draws, chains = 150, 2
        bearings = bearings or ["Bearing1_4", "Bearing3_3"]
    keys = iter(jax.random.split(jax.random.key(seed), 64))
    learning, test = jb.femto_split(jb.load_femto_features(features))
    if bearings:
        unknown = sorted(set(bearings) - set(test))
        if unknown:
            raise ValueError(f"not FEMTO test bearings: {unknown}")
        test = {b: test[b] for b in bearings}

    # 1. Health indicators ranked on the learning bearings.
    series = {f: [indicator(c, f) for c in learning.values()] for f in FEATURES}
    life_fraction = [t / t[-1] for t, _ in series["h_rms_g"]]
    ranking = jb.rank_indicators({f: [h for _, h in s] for f, s in series.items()},
                                 life_fraction)

    # 2. Physics-linked indicator, calibrated on the learning bearings' level at failure.
    deg, ind = physics_indicator(next(keys), SMOKE_TEST)
    level_at_failure = float(np.median([h[-1] for _, h in series["h_rms_g"]]))
    ind = ind.calibrated(level_at_failure)

    # 3. Priors from the learning bearings.
    fits = fit_learning(learning, series["h_rms_g"], ind)
    rate = jb.ParisPriors(rate_at=A0)
    for f in fits.values():
        f["log_rate"] = float(rate.log_rate_of(f["m"], f["log_c"], f["dsigma"]))
    priors = jb.ParisPriors(
        m=robust_normal([f["m"] for f in fits.values()], 0.5),
        log_c=robust_normal([f["log_rate"] for f in fits.values()], 0.5),
        rate_at=A0,
        background=(0.0, 0.15),
        noise=(float(np.median([f["noise"] for f in fits.values()])),
               float(np.median([f["noise"] for f in fits.values()])) / 2),
    )

    # 4. Each test bearing, from its data up to truncation.
    results, details = {}, {}
    for name, cols in test.items():
        t, h = indicator(cols)
        rpm, dsigma = operating(cols)
        cycles = t * rpm / 60.0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            post = jb.run_nuts(cycles, h, dsigma, key=next(keys), a0=A0, priors=priors,
                               observe=ind, num_samples=draws, num_warmup=draws,
                               num_chains=chains, target_accept=0.95)
        # RUL: the spall reaching the failure size (exact crossing); a bearing whose
        # posterior spall is already past it has RUL 0.
        rul_cycles = jb.rul_samples(post.samples, float(cycles[-1]), ind.failure_size,
                                    dsigma, noise=False)
        never = float(np.mean(~np.isfinite(rul_cycles)))
        beyond = float(np.mean(rul_cycles * 60.0 / rpm >= HORIZON_S))
        rul_s = np.clip(rul_cycles, 0.0, HORIZON_S * rpm / 60.0) * 60.0 / rpm
        pct = jb.percentiles(rul_s)
        point = jb.phm2012_point_estimate(rul_s, horizon=HORIZON_S)
        results[name] = {"rul_s": point, "rul_5_s": pct["5"], "rul_95_s": pct["95"]}
        details[name] = {
            "current_time_s": float(cols["t_elapsed_nominal_s"][-1]),
            "rul_mean_s": float(np.mean(rul_s)),
            "rul_median_s": pct["50"],
            "actual_rul_s": jb.FEMTO_TEST_RUL_S[name],
            "share_never_failing": never,
            "share_beyond_horizon": beyond,
            "last_indicator": float(h[-1]),
            "posterior": {k: {"mean": v["mean"], "std": v["std"], "r_hat": v["r_hat"],
                              "n_eff": v["n_eff"]} for k, v in post.summary.items()},
            "divergences": post.divergences,
            "sampler_warnings": [str(w.message) for w in caught],
        }
        if plot:
            _plot_bearing(folder / f"{name}.png", name, t, h, post, ind, dsigma, rpm,
                          level_at_failure, results[name], details[name], next(keys))
    actual = {b: jb.FEMTO_TEST_RUL_S[b] for b in results}
    score = jb.phm2012_score(actual, {b: r["rul_s"] for b, r in results.items()})
    score_median = jb.phm2012_score(actual, {b: d["rul_median_s"] for b, d in details.items()})
    write_text(out, json.dumps(results, indent=2))
    summary = {
        "score": score["score"], "score_with_median": score_median["score"],
        "percent_error": score["percent_error"],
        "accuracy": score["accuracy"], "indicator_ranking": ranking,
        "level_at_failure": level_at_failure, "failure_spall_m": ind.failure_size,
        "gain": float(ind.gain), "a0_m": A0, "learning_fits": fits,
        "priors": {"m": priors.m, "log_rate_at_a0": priors.log_c, "noise": priors.noise,
                   "log_background": priors.background},
        "bearings": details, "draws": draws, "chains": chains,
    }
    write_text(folder / "summary.json", json.dumps(summary, indent=2))
    _table(folder / "summary.md", results, details, score, score_median, ranking)
    if plot:
        _plot_overview(folder / "learning_and_physics.png", series, learning, deg, ind,
                       level_at_failure)
    return {"results": results, **summary}


def _table(path, results, details, score, score_median, ranking):
    lines = ["| bearing | t at truncation (s) | RUL 5 % | median | RUL 95 % | point `rul_s` |"
             " actual | Er (%) | A |", "|---|---|---|---|---|---|---|---|---|"]
    for b, r in results.items():
        d = details[b]
        lines.append(f"| {b} | {d['current_time_s']:.0f} | {r['rul_5_s']:.0f} | "
                     f"{d['rul_median_s']:.0f} | {r['rul_95_s']:.0f} | {r['rul_s']:.0f} | "
                     f"{d['actual_rul_s']:.0f} | "
                     f"{score['percent_error'][b]:.1f} | {score['accuracy'][b]:.3f} |")
    lines.append(f"\nPHM 2012 score (mean A, higher is better): {score['score']:.3f} with the "
                 f"point estimates; {score_median['score']:.3f} with the medians\n")
    lines.append(jb.ranking_table(ranking))
    write_text(path, "\n".join(lines) + "\n")


def _plot_bearing(path, name, t, h, post, ind, dsigma, rpm, level, result, detail, key):
    grid_s = np.linspace(0.0, t[-1] + 3 * max(result["rul_95_s"], detail["actual_rul_s"]), 300)
    grid = grid_s * rpm / 60.0
    s = post.samples
    idx = np.arange(0, s["m"].size, max(s["m"].size // 400, 1))
    a = jb.paris_crack(grid[None, :], s["m"][idx, None], np.exp(s["log_c"][idx, None]),
                       dsigma, s["a0"][idx, None])
    a = np.where(np.isfinite(a), a, 1e3)
    b = s["background"][idx, None] if "background" in s else 1.0
    paths = np.sqrt(b**2 + (np.asarray(ind(a)) ** 2 - float(ind.background) ** 2))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, h, ".", ms=3, label="normalised RMS (blocks of 100 s)")
    ax.fill_between(grid_s, np.percentile(paths, 5, 0), np.percentile(paths, 95, 0),
                    alpha=0.3, label="predicted path, 90 % band")
    ax.plot(grid_s, np.percentile(paths, 50, 0), lw=1)
    ax.axhline(level, color="k", ls=":", label="level at failure")
    ax.axvline(t[-1] + detail["actual_rul_s"], color="r", ls="--", label="actual end of life")
    ax.axvline(t[-1] + result["rul_s"], color="g", ls="--", label="predicted (point)")
    ax.set(xlabel="time (s)", ylabel="RMS / healthy RMS", title=name, yscale="log")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _plot_overview(path, series, learning, deg, ind, level):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for (t, h), name in zip(series["h_rms_g"], learning):
        axes[0].plot(t, h, lw=0.8, label=name)
    axes[0].axhline(level, color="k", ls=":", label="level at failure (median)")
    axes[0].set(xlabel="time (s)", ylabel="RMS / healthy RMS", yscale="log",
                title="learning bearings")
    axes[0].legend(fontsize=7)
    a = np.linspace(0, deg.length[-1], 300)
    axes[1].plot(deg.length * 1e3, deg.features["rms"], "o", ms=3, label="simulated RMS (g)")
    fault = np.sqrt(np.asarray(ind(a)) ** 2 - float(ind.background) ** 2) / float(ind.gain)
    axes[1].plot(a * 1e3, fault, label="g(a) as the indicator uses it (linear past a_f)")
    axes[1].axvline(ind.failure_size * 1e3, color="k", ls=":", label="failure size")
    axes[1].set(xlabel="outer-race spall length (mm)", ylabel="RMS (g)",
                title="FEMTO bearing, simulated")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--features", type=pathlib.Path, default=DEFAULT_CSV,
                   help="FEMTO per-snapshot feature table (femto_snapshot_features.csv)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path(
        "out/femto_rul/results.json"), help="results JSON (plots go next to it)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=int, default=1000, help="NUTS draws per chain")
    p.add_argument("--chains", type=int, default=4)
    p.add_argument("--bearings", nargs="*", default=None, help="subset of test bearings")
    p.add_argument("--no-plot", action="store_true")
    a = p.parse_args()
    r = main(features=a.features, out=a.out, seed=a.seed, draws=a.samples, chains=a.chains,
             bearings=a.bearings, plot=not a.no_plot)
    print(json.dumps({"score": r["score"], "results": r["results"]}, indent=2))
