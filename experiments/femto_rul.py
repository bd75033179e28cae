# %% [markdown]
# # Remaining useful life of the 11 FEMTO / PRONOSTIA test bearings (IEEE PHM 2012)
#
# The challenge's task: from the six learning bearings (run to failure) and each test
# bearing's data up to its truncation point, predict the test bearing's RUL in seconds.
#
# **The method (issue 16): a two-stage, population-informed Bayesian model.**
#
# 1. Indicator: the horizontal RMS of every snapshot, averaged over blocks of 10
#    snapshots (100 s) aligned on the last snapshot (so that the RUL counts from the last
#    snapshot, not the last complete block), normalised by the bearing's healthy level
#    (the median of the first half of the blocks it has). The time and spectral features
#    are ranked by monotonicity, robustness, trendability and prognosability on the
#    learning bearings only, with the distance of each snapshot's 16-band spectrum from
#    the bearing's own healthy baseline (`jb.baseline_distance`) among them. The model
#    runs on the RMS (which the physics links to the spall; the challenge's failure is
#    an amplitude) or on the spectral table's best-ranked rising column, as the protocol
#    (4.) chooses (since 2026-12-24; the RMS alone before). A table says what each test
#    bearing shows at its truncation (the last block against its healthy range; no
#    labels).
# 2. Population: one hierarchical NumPyro model over the six learning bearings
#    (`jb.fit_population`): each has a healthy stage, an onset and a propagation stage
#    that ends at its recorded failure; onset and propagation times, the rise to failure,
#    the noise and (Paris shape) the exponent are partially pooled, with per-condition
#    offsets of the onset and propagation times.
# 3. A test bearing: NUTS on its own blocks up to truncation with the population
#    predictive for its condition as prior (`jb.run_two_stage_batch`, every bearing in
#    one program; since 2026-12-25 each NUTS transition followed by a grid move of the
#    onset, `--onset-cells`); RUL per draw = onset +
#    propagation - now. A bearing that is still flat gets the time to onset plus the
#    propagation time. `rul_s` is the Bayes action of the challenge's score.
# 4. Protocol: the indicator (above), the propagation shape (exponential, Paris, or
#    since 2026-12-24 the Paris-law spall through each operating condition's simulated
#    RMS map, `paris-physics`, on the RMS only) and
#    the truncation model (censored, or a cut at a uniformly random point of the life)
#    are chosen together by leave-one-bearing-out on the learning bearings, each
#    truncated at 50, 70 and 90 % of its life (their RULs are known); only then are the
#    11 test bearings run, once. The actual RULs only score.
#    A cut (`now_fraction=(0, 1)`: the factor 1 / T_f) is an assumption about how a
#    benchmark truncates run-to-failure records; a bearing monitored in the field is
#    censored, not cut. Since 2026-12-24 the protocol chooses between the two (before,
#    the cut was a row fixed beforehand); its cases are cut at fractions of their lives,
#    so it favours the cut by construction. One more row: the model the protocol did not
#    choose, for comparison.
# 5. Baselines in the same table: RUL = 0; the learning bearings' mean life minus the
#    elapsed time (0 when past); a one-stage exponential fit of the same indicator; the
#    previous method (Paris law from t = 0 through the physics-linked indicator; skipped
#    with `--no-previous`);
#    PHM 2012 score and mean absolute percentage error, with 95 % bootstrap intervals over
#    bearings.
#
#     python experiments/femto_rul.py --features \
#         ../shared/data/run_to_failure/femto_pronostia/features/femto_snapshot_features.csv \
#         --out out/femto_rul/results.json
#
# `--quick` (or `SMOKE_TEST=1`) shrinks the samples, the protocol and the set of test bearings.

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
PHYSICS_STREAM = 10**6  # fold_in tag of paris-physics's keys (> 512: no main key's index)
HORIZON_S = 100_000.0  # RULs are capped here (3.6x the longest learning life)
FEATURES = ("h_rms_g", "v_rms_g", "h_kurtosis", "h_crest_factor", "h_skewness", "h_p2p_g")
SPECTRAL = ("h_band_00_08k", "h_band_40_48k", "h_band_96_104k", "h_spectral_entropy",
            "h_spectral_kurtosis_max", "h_env_bpfo_db", "h_env_bpfi_db", "v_band_96_104k")
SPECTRAL_CSV = "femto_snapshot_spectral_features.csv"
FRACTIONS = (0.5, 0.7, 0.9)  # truncation points of the leave-one-bearing-out protocol
# The onset move of the bearings' fits (jb.run_two_stage_batch's onset_cells). Since
# 2026-12-25 07:00 the default, on the leave-one-out alone: with it the protocol's best
# candidate scored 0.185 (exponential, cut), without it 0.162 (Paris, cut), the same
# population fits and keys; the test bearings were run after the choice.
ONSET_CELLS = 128
# "paris-physics": the Paris-law spall through each operating condition's simulated RMS
# map (`jb.PhysicsLinkedIndicator`, calibrated to the population's level at failure);
# for the RMS indicator only, the quantity the map simulates.
CANDIDATES = ("exponential", "paris", "paris-physics")
# How the model reads "now": right censoring (a unit monitored at a time independent of
# its life), or a cut at a uniformly random point of its life (now_fraction=(0, 1)).
TRUNCATIONS = {"censored": None, "cut": (0.0, 1.0)}
# The population fit's sampler (`jb.fit_population`): "gibbs", NUTS with the units'
# propagation shares moved by Metropolis-within-Gibbs and chains from dispersed prior
# draws (the library's default since 2026-12-25); "nuts", NUTS alone from the prior
# median (the sampler before). On the six learning bearings (RMS, exponential, seed 0)
# the nuts chains agreed with each other (r-hat <= 1.004 on the hyper-parameters) but
# placed Bearing3_1's share at 0.065 +- 0.012, where the gibbs chains find most of its
# mass at 0.015 +- 0.028 (a rise within its last block); the model's log density, in the
# same coordinates, averaged 511.2-511.9 over the nuts chains, 515.7-516.9 over gibbs's.
SAMPLERS = {"gibbs": {"share_cells": 512, "init": "prior"},
            "nuts": {"share_cells": None, "init": "median"}}
BANDS = 16  # 0.8 kHz bands of the spectral table (0-12.8 kHz), per channel
# The indicators the protocol chooses from: the horizontal RMS (which the physics links to
# the spall) and "best", the spectral table's best-ranked rising column on the learning
# bearings (`SPECTRAL`; the baseline distances are left out: their baseline is the first
# half of whatever history they are given, so a truncated learning bearing's would differ
# from the one ranked).
INDICATORS = ("h_rms_g", "best")
DATA = pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data"))
DEFAULT_CSV = DATA / "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv"


def indicator(cols, column="h_rms_g"):
    """(time s, normalised block-mean indicator) of one bearing: blocks aligned on the
    last snapshot, so that the last value is stamped with the last snapshot's time."""
    t, x = jb.block_average(cols[column], cols["t_elapsed_nominal_s"], BLOCK, align="end")
    if column.endswith("_skewness"):
        x = jb.shifted_to_one(x)  # signed, near 0: robustness divides by it
    h, _ = jb.normalise_to_healthy(x)
    return t, h


def operating(cols):
    rpm, load = float(cols["speed_rpm"][0]), float(cols["load_N"][0])
    return rpm, load / 1000.0  # revolutions per minute; dsigma: the load in kN


def physics_indicator(key, smoke, rpm=1800.0, load_n=4000.0):
    """Simulated RMS of the FEMTO bearing against outer-race spall length, at one
    operating condition (speed `rpm`, radial load `load_n`)."""
    geometry = jb.get_bearing("femto-pronostia")
    # The default 15 kHz resonator lies above FEMTO's 12.8 kHz Nyquist frequency.
    params = jb.ModelParameters.for_bearing(geometry).with_resonance(6000.0)
    model = jb.BearingModel(geometry, params)
    op = jb.OperatingConditions.from_rpm(rpm, load_n=load_n)
    lengths = np.linspace(0.0, 3e-3, 9 if smoke else 50)
    deg = jb.simulate_degradation(model, op, lengths, lengths / 30, kind="outer",
                                  duration=0.02 if smoke else 0.1, fs=jb.FEMTO_FS, key=key)
    return deg, jb.PhysicsLinkedIndicator.from_degradation(deg, "rms")


def physics_maps(bearings, keys, smoke):
    """One uncalibrated physics map per operating condition of `bearings` (FEMTO's
    three speeds and loads; known inputs, not labels), a key from the iterator `keys`
    for each, in the conditions' order."""
    conditions = {condition_of(c): c for c in bearings.values()}
    maps = {}
    for cond, cols in sorted(conditions.items()):
        rpm, kn = operating(cols)
        maps[cond] = physics_indicator(next(keys), smoke, rpm, 1000.0 * kn)[1]
    return maps


def key_streams(seed):
    """The run's two key streams: the main one (every candidate but paris-physics, the
    test bearings, the baselines) and paris-physics's own (its maps and leave-one-out),
    folded in with a tag no split of the main stream reaches, so that adding the
    physics candidate leaves every other draw as it was."""
    root = jax.random.key(seed)
    return (iter(jax.random.split(root, 512)),
            iter(jax.random.split(jax.random.fold_in(root, PHYSICS_STREAM), 64)))


def shape_of(kind, units, column, maps=None):
    """The `jb.Propagation` of candidate `kind` for a population of `units`: one shape,
    or for "paris-physics" one per condition, each condition's map calibrated to the
    units' median level at failure (of the RMS `column`)."""
    if kind != "paris-physics":
        return jb.Propagation(kind)
    if column != "h_rms_g" or maps is None:
        raise ValueError("paris-physics needs the RMS indicator and the physics maps")
    level = float(np.median([indicator(c, column)[1][-1] for c in units.values()]))
    shapes = {}
    for cond in {condition_of(c) for c in units.values()}:
        g = maps[cond].calibrated(level)
        shapes[cond] = jb.Propagation("paris", observe=g, a0=A0, af=g.failure_size)
    return shapes


def fit_learning(learning, series, maps):
    """Least-squares Paris fit (m, ln C) of each learning bearing's indicator `(t, h)`
    in `series` (same order as `learning`) through its condition's map in `maps`."""
    fits = {}
    for (name, cols), (t, h) in zip(learning.items(), series):
        rpm, dsigma = operating(cols)
        ind = maps[condition_of(cols)]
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


def condition_of(cols):
    return int(cols["condition"][0])


def previous_method(learning, test, keys, *, draws, chains, smoke):
    """The method before issue 16 (a baseline): the Paris law from a 10 um spall at t = 0
    through the physics-linked indicator (one map per operating condition, since
    2026-12-24; condition 1's for all before), priors from least-squares fits of the
    learning bearings, NUTS per test bearing (its chains from dispersed prior draws
    since 2026-12-24; from one point before)."""
    series = [indicator(c) for c in learning.values()]
    level_at_failure = float(np.median([h[-1] for _, h in series]))
    maps = {c: m.calibrated(level_at_failure)
            for c, m in physics_maps({**learning, **test}, keys, smoke).items()}
    fits = fit_learning(learning, series, maps)
    rate = jb.ParisPriors(rate_at=A0)
    for f in fits.values():
        f["log_rate"] = float(rate.log_rate_of(f["m"], f["log_c"], f["dsigma"]))
    noise = float(np.median([f["noise"] for f in fits.values()]))
    priors = jb.ParisPriors(m=robust_normal([f["m"] for f in fits.values()], 0.5),
                            log_c=robust_normal([f["log_rate"] for f in fits.values()], 0.5),
                            rate_at=A0, background=(0.0, 0.15), noise=(noise, noise / 2))
    out = {}
    for name, cols in test.items():
        t, h = indicator(cols)
        rpm, dsigma = operating(cols)
        ind = maps[condition_of(cols)]
        cycles = t * rpm / 60.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            post = jb.run_nuts(cycles, h, dsigma, key=next(keys), a0=A0, priors=priors,
                               observe=ind, num_samples=draws, num_warmup=draws,
                               num_chains=chains, target_accept=0.95)
        now = float(cols["t_elapsed_nominal_s"][-1]) * rpm / 60.0
        rul_cycles = jb.rul_samples(post.samples, now, ind.failure_size, dsigma, noise=False)
        rul_s = np.clip(rul_cycles, 0.0, HORIZON_S * rpm / 60.0) * 60.0 / rpm
        out[name] = {"rul_s": jb.phm2012_point_estimate(rul_s, horizon=HORIZON_S),
                     "rul_median_s": jb.percentiles(rul_s)["50"]}
    return out, {"level_at_failure": level_at_failure,
                 "failure_spall_m": {c: m.failure_size for c, m in maps.items()},
                 "learning_fits": fits}


def fit_population(learning: dict, propagation, key, cfg, column="h_rms_g", maps=None):
    series = [indicator(c, column) for c in learning.values()]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        pop = jb.fit_population([t for t, _ in series], [h for _, h in series],
                                [condition_of(c) for c in learning.values()], key=key,
                                units=list(learning),
                                propagation=shape_of(propagation, learning, column, maps),
                                num_samples=cfg["draws"], num_warmup=cfg["draws"],
                                num_chains=cfg["chains"], max_tree_depth=cfg["depth"],
                                **SAMPLERS[cfg.get("population_sampler", "gibbs")])
    return pop, [str(w.message) for w in caught]


def predict(cases, key, cfg, *, column="h_rms_g", now_fraction=None):
    """RUL distributions (s) of several bearings at once (`jb.run_two_stage_batch`):
    each case a dict with its rows `cols` (up to "now") and its `prior` (a population
    predictive); `now_fraction`: the records were cut at that fraction of their lives.
    Returns one `(row, posterior, (t, h))` per case. Cases of one propagation share a
    batch: one for a shape without a map, one per map (per condition and population)
    for paris-physics."""
    series = [indicator(c["cols"], column) for c in cases]
    groups = {}
    for i, c in enumerate(cases):
        # equal shapes without a map share a batch (and the key)
        groups.setdefault(jb.prognosis.shape_key(c["propagation"]), []).append(i)
    posts = [None] * len(cases)
    for g, (k, idx) in zip(jax.random.split(key, len(groups)), groups.items()):
        batch = jb.run_two_stage_batch(
            [series[i][0] for i in idx], [series[i][1] for i in idx],
            prior=[cases[i]["prior"] for i in idx], key=key if len(groups) == 1 else g,
            propagation=cases[idx[0]]["propagation"],
            nows=[float(cases[i]["cols"]["t_elapsed_nominal_s"][-1]) for i in idx],
            num_samples=cfg["draws"], num_warmup=cfg["draws"], num_chains=cfg["chains"],
            now_fraction=now_fraction, target_accept=cfg.get("target_accept", 0.99),
            max_tree_depth=cfg.get("unit_depth", 10), onset_cells=cfg.get("onset_cells"))
        for i, post in zip(idx, batch):
            posts[i] = post
    out = []
    for post, th in zip(posts, series):
        pct = jb.percentiles(post.rul)
        row = {"rul_s": jb.phm2012_point_estimate(post.rul), "rul_5_s": pct["5"],
               "rul_median_s": pct["50"], "rul_95_s": pct["95"],
               "onset_s": float(np.median(post.samples["onset"])),
               "p_onset_passed": float(np.mean(post.samples["onset"] < post.now)),
               "divergences": post.divergences,
               "chain_log_density": [round(v, 2) for v in post.chain_log_density],
               "sampler_warnings": list(post.warnings)}
        out.append((row, post, th))
    jax.clear_caches()  # each padded length compiles anew: free the old executables
    return out


def truncated(cols, fraction):
    """The rows of a run-to-failure bearing up to `fraction` of its life."""
    t = cols["t_elapsed_nominal_s"]
    keep = t <= fraction * t[-1]
    return {k: v[keep] for k, v in cols.items()}


def label_of(column, propagation, truncation):
    """A candidate's name: `"<propagation>, <truncation>"`, `" on <column>"` added for an
    indicator other than the horizontal RMS."""
    return f"{propagation}, {truncation}" + ("" if column == "h_rms_g" else f" on {column}")


def leave_one_out(learning, propagation, keys, cfg, column="h_rms_g",
                  truncations=tuple(TRUNCATIONS), maps=None):
    """Leave-one-bearing-out on the learning bearings: each is predicted at the
    truncation points `cfg["fractions"]` from a population of the other five (fitted on
    the indicator `column`), under each truncation model (one population serves them
    all; every case of a truncation model in one batch). Returns one result per
    candidate (`label_of`)."""
    cases = []
    for held in cfg.get("held_out") or learning:
        others = {b: c for b, c in learning.items() if b != held}
        pop, _ = fit_population(others, propagation, next(keys), cfg, column, maps)
        life = float(learning[held]["t_elapsed_nominal_s"][-1])
        for frac in cfg["fractions"]:
            cols = truncated(learning[held], frac)
            now = float(cols["t_elapsed_nominal_s"][-1])
            cases.append({"cols": cols,
                          "propagation": pop.propagation_for(condition_of(cols)),
                          "prior": pop.prior_for(condition_of(cols), key=next(keys)),
                          "meta": {"bearing": held, "fraction": frac, "now_s": now,
                                   "actual_rul_s": life - now}})
    out = {}
    for tr in truncations:
        rows = [{**row, **c["meta"]} for c, (row, _, _) in zip(
            cases, predict(cases, next(keys), cfg, column=column,
                           now_fraction=TRUNCATIONS[tr]))]
        out[label_of(column, propagation, tr)] = {
            **_protocol_scores(rows), "indicator": column, "propagation": propagation,
            "truncation": tr}
    return out


def _protocol_scores(cases):
    actual = np.array([c["actual_rul_s"] for c in cases])
    point = np.array([c["rul_s"] for c in cases])
    score = jb.phm2012_score(actual, point)
    inside = np.mean([c["rul_5_s"] <= c["actual_rul_s"] <= c["rul_95_s"] for c in cases])
    # the posterior median as the point, for comparison (the protocol chooses by `score`)
    median = jb.phm2012_score(actual, np.array([c["rul_median_s"] for c in cases]))
    return {"cases": cases, "score": score["score"],
            "mape": float(np.mean(np.abs(score["percent_error"]))),
            "coverage_5_95": float(inside), "score_median": median["score"]}


def exponential_baseline(cols, level, cap, column="h_rms_g"):
    """One-stage exponential model of the same indicator: ln h = a + b t by least squares
    on the second half of the bearing's blocks, extrapolated to the learning bearings'
    median level at failure; `cap` when it does not rise (b <= 0)."""
    t, h = indicator(cols, column)
    half = t.size // 2
    b, a = np.polyfit(t[half:], np.log(h[half:]), 1)
    now = float(cols["t_elapsed_nominal_s"][-1])
    if b <= 0:
        return cap
    return float(np.clip((np.log(level) - a) / b - now, 0.0, cap))


def bootstrap(actual: dict, predicted: dict, key, n=2000):
    """95 % intervals of the PHM score and the MAPE, resampling bearings."""
    names = sorted(actual)
    sc = jb.phm2012_score(actual, predicted)
    acc = np.array([sc["accuracy"][b] for b in names])
    err = np.abs(np.array([sc["percent_error"][b] for b in names]))
    idx = np.asarray(jax.random.randint(key, (n, len(names)), 0, len(names)))
    s, m = acc[idx].mean(axis=1), err[idx].mean(axis=1)
    return {"score": sc["score"], "score_95": [float(np.percentile(s, 2.5)),
                                               float(np.percentile(s, 97.5))],
            "mape": float(err.mean()), "mape_95": [float(np.percentile(m, 2.5)),
                                                   float(np.percentile(m, 97.5))]}


DISTANCES = ("h_baseline_distance", "v_baseline_distance")


def read_spectral(features, bearings):
    """Rows of the spectral table (beside `features`) of `bearings`: name -> snapshot ->
    row; {} when the table is absent."""
    path = pathlib.Path(features).parent / SPECTRAL_CSV
    if not path.is_file():
        return {}
    import csv

    rows = {}
    with path.open(newline="") as fh:
        for r in csv.DictReader(fh):
            if r["bearing"] in bearings:
                rows.setdefault(r["bearing"], {})[int(float(r["snapshot"]))] = r
    return rows


def spectral_columns(rows, cols):
    """The spectral indicators of one bearing, aligned on its rows `cols` (up to now):
    the table's columns `SPECTRAL` (envelope dB as power ratios, positive as robustness
    needs) and the distance of each snapshot's 16-band spectrum from the bearing's own
    healthy baseline (`jb.baseline_distance`, per channel; the baseline is the first half
    of the snapshots it has)."""
    snaps = [int(s) for s in cols["snapshot"]]
    part = {"t_elapsed_nominal_s": cols["t_elapsed_nominal_s"]}
    for f in SPECTRAL:
        part[f] = np.array([float(rows[s][f]) for s in snaps])
        if f.endswith("_db"):
            part[f] = 10 ** (part[f] / 10)
    for ch in "hv":
        names = [k for k in rows[snaps[0]] if k.startswith(f"{ch}_band_")]
        if len(names) != BANDS:
            raise ValueError(f"the spectral table has {len(names)} {ch}_band_ columns, "
                             f"expected {BANDS}")
        bands = np.array([[float(rows[s][k]) for k in names] for s in snaps])
        part[f"{ch}_baseline_distance"] = jb.baseline_distance(bands)
    return part


def spectral_ranking(rows, learning):
    """The four criteria of the spectral features on the learning bearings (`rows`:
    `read_spectral`'s)."""
    if not rows:
        return []
    series, fractions = {}, []
    for name, cols in learning.items():
        part = spectral_columns(rows[name], cols)
        for f in SPECTRAL + DISTANCES:
            series.setdefault(f, []).append(indicator(part, f)[1])
        t, _ = indicator(part, SPECTRAL[0])
        fractions.append(t / t[-1])
    return jb.rank_indicators(series, fractions)


def indicator_candidates(rows, indicators, spectral, learning, test):
    """The protocol's indicator columns (`INDICATORS`, "best" resolved on the learning
    bearings' ranking `spectral`), and the bearings' rows with the spectral table's
    `SPECTRAL` columns (`rows`: `read_spectral`'s) added, aligned on their snapshots,
    when one is requested."""
    columns = []
    for name in indicators:
        if name == "best":
            rising = [r for r in spectral if r["indicator"] in SPECTRAL
                      and r["trendability"] > 0]
            if not rising:  # no spectral table beside the features
                continue
            name = max(rising, key=lambda r: r["score"])["indicator"]
        elif name not in FEATURES + SPECTRAL:
            raise ValueError(f"indicator {name!r} is not one of {FEATURES + SPECTRAL} "
                             "or 'best'")
        if name not in columns:
            columns.append(name)
    if all(c in FEATURES for c in columns):
        return tuple(columns), learning, test

    def merged(name, cols):
        part = spectral_columns(rows[name], cols)
        return {**cols, **{f: part[f] for f in SPECTRAL}}

    return (tuple(columns), {b: merged(b, c) for b, c in learning.items()},
            {b: merged(b, c) for b, c in test.items()})


def at_truncation(rows, test, ranking, spectral, top=3):
    """What each test bearing's data show at its truncation (no labels): for the RMS and
    the `top` best-ranked rising indicators of each table, the last block over the largest
    block of the healthy half (> 1: it has left its healthy range). `rows`:
    `read_spectral`'s."""
    rising = [r["indicator"] for r in ranking if r["trendability"] > 0]
    names = (["h_rms_g"] + [n for n in rising if n != "h_rms_g"])[: top + 1]
    spec = [r["indicator"] for r in spectral if r["trendability"] > 0][:top] if rows else []
    out = {}
    for b, cols in test.items():
        part = {**cols, **(spectral_columns(rows[b], cols) if b in rows else {})}
        out[b] = {}
        for f in [f for f in names + spec if f in part]:  # a bearing without spectra
            t, h = indicator(part, f)
            out[b][f] = float(h[-1] / np.max(h[: max(h.size // 2, 1)]))
    return out


def main(*, features=DEFAULT_CSV, out=pathlib.Path("out/femto_rul/results.json"),
         seed: int = 0, draws: int = 500, chains: int = 4, bearings=None,
         plot: bool = True, quick: bool = SMOKE_TEST, previous: bool = True,
         candidates=CANDIDATES, protocol_run: bool = True, cut_row: bool = True,
         indicators=INDICATORS, target_accept: float = 0.99,
         population_sampler: str = "gibbs",
         onset_cells: int | None = ONSET_CELLS) -> dict:
    jax.config.update("jax_enable_x64", True)
    if population_sampler not in SAMPLERS:  # before any folder is made
        raise ValueError(f"population_sampler must be one of {tuple(SAMPLERS)}, got "
                         f"{population_sampler!r}")
    jb.prognosis.check_onset_cells(onset_cells)
    out = pathlib.Path(out)
    folder = out.parent
    folder.mkdir(parents=True, exist_ok=True)
    # "depth": the population fit's NUTS tree depth; "unit_depth": the unit fits'
    cfg = {"draws": draws, "chains": chains, "depth": 8, "unit_depth": 10, "fractions": FRACTIONS,
           "target_accept": target_accept, "population_sampler": population_sampler,
           "onset_cells": onset_cells}
    jb.prognosis.check_nuts_settings(target_accept=target_accept, num_samples=draws,
                                     num_warmup=draws, num_chains=chains,
                                     max_tree_depth=cfg["depth"])
    if quick:
        cfg.update(draws=100, chains=2, depth=6, fractions=(0.7,), held_out=("Bearing3_1",))
        bearings = bearings or ["Bearing1_4", "Bearing3_3"]
        candidates = candidates[:1]
    unknown = sorted(set(candidates) - set(CANDIDATES))
    if unknown or not candidates:
        raise ValueError(f"candidates must be among {CANDIDATES}, got {candidates!r}")
    physics = "paris-physics" in (candidates if protocol_run else candidates[:1])
    if physics and "h_rms_g" not in indicators:
        raise ValueError("paris-physics runs on the RMS: put h_rms_g among the indicators "
                         f"(got {list(indicators)})")
    if not protocol_run and physics and indicators[0] != "h_rms_g":
        raise ValueError("--no-protocol uses the first indicator and candidate: "
                         "paris-physics needs h_rms_g first")
    keys, physics_keys = key_streams(seed)
    learning, test = jb.femto_split(jb.load_femto_features(features))
    if bearings:
        unknown = sorted(set(bearings) - set(test))
        if unknown:
            raise ValueError(f"not FEMTO test bearings: {unknown}")
        test = {b: test[b] for b in bearings}

    # 1. Indicators ranked on the learning bearings only.
    series = {f: [indicator(c, f) for c in learning.values()] for f in FEATURES}
    life_fraction = [t / t[-1] for t, _ in series["h_rms_g"]]
    ranking = jb.rank_indicators({f: [h for _, h in s] for f, s in series.items()},
                                 life_fraction)
    spectral_rows = read_spectral(features, {**learning, **test})  # the table, read once
    spectral = spectral_ranking(spectral_rows, learning)
    columns, learning, test = indicator_candidates(spectral_rows, indicators, spectral,
                                                   learning, test)

    # 2. The protocol: the indicator, the propagation shape and the truncation model
    # chosen together by leave-one-bearing-out. Each candidate's cases are written as
    # they complete (a long run keeps its work).
    # The physics candidate draws from its own key stream (`key_streams`), its maps too;
    # it runs last, on the RMS only (the quantity its maps simulate).
    maps = physics_maps({**learning, **test}, physics_keys, quick) if physics else None
    protocol = {}
    if protocol_run:
        runs = [(col, c) for col in columns for c in candidates if c != "paris-physics"]
        runs += [("h_rms_g", "paris-physics")] if physics else []
        for column, c in runs:
            stream = physics_keys if c == "paris-physics" else keys
            protocol.update(leave_one_out(learning, c, stream, cfg, column, maps=maps))
            write_text(folder / "protocol.json", json.dumps(protocol, indent=2, default=float))
        best = protocol[max(protocol, key=lambda c: protocol[c]["score"])]
        column, chosen, truncation = best["indicator"], best["propagation"], best["truncation"]
    else:  # fixed beforehand, not chosen: the RMS, the first shape, censored
        column, chosen, truncation = columns[0], candidates[0], "censored"
    other = next(tr for tr in TRUNCATIONS if tr != truncation)

    # 3. The test bearings, once, with the chosen indicator, shape and truncation model.
    pop, pop_warnings = fit_population(learning, chosen, next(keys), cfg, column, maps)
    cases = [{"cols": cols, "propagation": pop.propagation_for(condition_of(cols)),
              "prior": pop.prior_for(condition_of(cols), key=next(keys))}
             for cols in test.values()]
    results, details = {}, {}
    for name, (row, post, (t, h)) in zip(test, predict(
            cases, next(keys), cfg, column=column, now_fraction=TRUNCATIONS[truncation])):
        cols = test[name]
        results[name] = {k: row[k] for k in ("rul_s", "rul_5_s", "rul_95_s")}
        details[name] = {**row, "current_time_s": float(cols["t_elapsed_nominal_s"][-1]),
                         "actual_rul_s": jb.FEMTO_TEST_RUL_S[name],
                         "last_indicator": float(h[-1])}
        if plot:
            _plot_bearing(folder / f"{name}.png", name, t, h, post,
                          pop.propagation_for(condition_of(cols)),
                          results[name], details[name], column)

    # 4. Baselines on the same bearings.
    actual = {b: jb.FEMTO_TEST_RUL_S[b] for b in results}
    lives = np.array([float(c["t_elapsed_nominal_s"][-1]) for c in learning.values()])
    level = float(np.median([indicator(c, column)[1][-1] for c in learning.values()]))
    now = {b: float(c["t_elapsed_nominal_s"][-1]) for b, c in test.items()}
    table = {
        "RUL = 0": {b: 0.0 for b in results},
        "mean learning life - elapsed": {b: max(lives.mean() - now[b], 0.0) for b in results},
        "one-stage exponential": {b: exponential_baseline(test[b], level, float(lives.max()),
                                                          column) for b in results},
    }
    previous_info = None
    if previous:
        prev, previous_info = previous_method(learning, test, keys, draws=cfg["draws"],
                                              chains=cfg["chains"], smoke=quick)
        table["previous (Paris from t = 0)"] = {b: prev[b]["rul_s"] for b in results}
    label = f"two-stage population ({label_of(column, chosen, truncation)})"
    table[label] = {b: r["rul_s"] for b, r in results.items()}
    table[f"{label}, median"] = {b: d["rul_median_s"] for b, d in details.items()}
    other_rows = {}
    if cut_row:  # the other reading of the truncation, not chosen: for comparison
        for name, (row, _, _) in zip(test, predict(cases, next(keys), cfg, column=column,
                                                   now_fraction=TRUNCATIONS[other])):
            other_rows[name] = row
        table[f"two-stage population ({label_of(column, chosen, other)}; not chosen)"] = {
            b: r["rul_s"] for b, r in other_rows.items()}
    shown = at_truncation(spectral_rows, test, ranking, spectral)
    scores = {m: bootstrap(actual, p, next(keys)) for m, p in table.items()}
    score = jb.phm2012_score(actual, {b: r["rul_s"] for b, r in results.items()})
    write_text(out, json.dumps(results, indent=2))
    summary = {
        "score": score["score"], "percent_error": score["percent_error"],
        "accuracy": score["accuracy"], "methods": scores, "predictions": table,
        "chosen_propagation": chosen, "chosen_truncation": truncation,
        "chosen_indicator": column, "indicator_candidates": list(columns),
        "protocol": {c: {k: v for k, v in p.items()} for c, p in protocol.items()},
        "population": {"summary": pop.summary, "divergences": pop.divergences,
                       "warnings": pop_warnings,
                       "units": {u: {k: float(np.median(pop.samples[k][:, i]))
                                     for k in ("onset", "duration", "rise", "noise", "m")}
                                 for i, u in enumerate(pop.units)}},
        "indicator_ranking": ranking, "spectral_ranking": spectral,
        "previous_method": previous_info, "bearings": details, "settings": cfg,
        f"not_chosen_{other}": other_rows, "at_truncation": shown,
    }
    write_text(folder / "summary.json", json.dumps(summary, indent=2, default=float))
    _table(folder / "summary.md", results, details, scores, protocol,
           label_of(column, chosen, truncation),
           ranking, spectral, shown, cfg, quick)
    _warn_sampler(pop_warnings, protocol, details)
    if plot:
        _plot_population(folder / "learning_population.png", learning, pop, column)
    return {"results": results, **summary}


def add_onset_options(p):
    """`--onset-cells` and `--no-onset-move` (this script's and ims_rul.py's)."""
    p.add_argument("--onset-cells", type=int, default=ONSET_CELLS,
                   help="after each NUTS transition of a bearing's fit, move its onset by an "
                        "independence step from its conditional on this many cells "
                        "(jb.run_two_stage_batch's onset_cells, >= 8): chains then cross "
                        "between an onset passed and one ahead (default: %(default)s)")
    p.add_argument("--no-onset-move", action="store_true",
                   help="NUTS alone in the bearings' fits (the README's runs before "
                        "2026-12-25 07:00)")


def _table(path, results, details, scores, protocol, chosen, ranking, spectral, shown,
           cfg, quick):
    lines = []
    if quick:
        lines += ["**Smoke run (`--quick`)**: 2 test bearings, one held-out learning bearing "
                  f"at one cut, {cfg['draws']} draws x {cfg['chains']} chains: no result.\n"]
    lines += ["## 1. Leave-one-bearing-out on the learning bearings (chooses the indicator, "
              "the shape and the truncation model)\n"]
    if not protocol:
        lines.append(f"No leave-one-bearing-out run (`--no-protocol`): the indicator, shape "
                     f"and truncation model ({chosen}) were fixed beforehand, not chosen.\n")
    else:
        lines += ["| propagation, truncation [on indicator] | cases | PHM score | MAPE (%) | "
                  "5-95 % coverage | PHM score of the median |", "|---|---|---|---|---|---|"]
        for c, p in protocol.items():
            lines.append(f"| {c} | {len(p['cases'])} | {p['score']:.3g} | {p['mape']:.0f} "
                         f"| {p['coverage_5_95']:.2f} | {p['score_median']:.3g} |")
        lines.append(f"\nChosen: {chosen} (the highest leave-one-out score).")
    lines += ["\n## 2. Test bearings (two-stage population model, "
              f"{chosen})\n",
              "| bearing | t at truncation (s) | RUL 5 % | median | RUL 95 % | point `rul_s` |"
              " actual | P(onset passed) |", "|---|---|---|---|---|---|---|---|"]
    for b, r in results.items():
        d = details[b]
        lines.append(f"| {b} | {d['current_time_s']:.0f} | {r['rul_5_s']:.0f} | "
                     f"{d['rul_median_s']:.0f} | {r['rul_95_s']:.0f} | {r['rul_s']:.0f} | "
                     f"{d['actual_rul_s']:.0f} | {d['p_onset_passed']:.2f} |")
    lines += ["\n## 3. Methods on the same bearings (95 % bootstrap intervals over "
              "bearings)\n", "| method | PHM 2012 score | MAPE (%) |", "|---|---|---|"]
    for m, s in scores.items():
        lines.append(f"| {m} | {s['score']:.3f} [{s['score_95'][0]:.3f}, "
                     f"{s['score_95'][1]:.3f}] | {s['mape']:.0f} [{s['mape_95'][0]:.0f}, "
                     f"{s['mape_95'][1]:.0f}] |")
    names = list(next(iter(shown.values()))) if shown else []
    lines += ["\n## 4. What the test bearings show at truncation (no labels)\n",
              "Last block over the largest block of the bearing's healthy half (> 1: out of "
              "its healthy range), for the RMS and the best-ranked indicators.\n",
              "| bearing | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for b, v in shown.items():
        lines.append(f"| {b} | " + " | ".join(f"{v[n]:.2f}" if n in v else "-"
                                              for n in names) + " |")
    lines.append("\n## 5. Indicators ranked on the learning bearings\n")
    lines.append("Time-domain features:\n")
    lines.append(jb.ranking_table(ranking))
    if spectral:
        lines.append("\nSpectral features (with the distance from the healthy baseline):\n")
        lines.append(jb.ranking_table(spectral))
    write_text(path, "\n".join(lines) + "\n")


def _warn_sampler(pop_warnings, protocol, details):
    """The samplers' diagnostics, counted on stderr (each is in summary.json)."""
    import sys

    cases = [c for p in protocol.values() for c in p["cases"]]
    counts = {"population fit": len(pop_warnings),
              "leave-one-out cases": sum(bool(c["sampler_warnings"]) for c in cases),
              "test bearings": sum(bool(d["sampler_warnings"]) for d in details.values())}
    if any(counts.values()):
        print("femto_rul: NUTS diagnostics (r-hat, effective samples, divergences; see "
              "summary.json and protocol.json): " + ", ".join(
                  f"{k} {v}" for k, v in counts.items()), file=sys.stderr)


def _paths(post, propagation, grid, n=300):
    s = post.samples
    idx = np.arange(0, s["onset"].size, max(s["onset"].size // n, 1))
    m = s["m"][idx, None] if "m" in s else 2.0
    path, _ = jb.prognosis.latent_path(
        grid[None, :], onset=s["onset"][idx, None], duration=s["duration"][idx, None],
        rise=s["rise"][idx, None], beta=s["beta"][idx, None], m=m, propagation=propagation,
        smoothing=50.0)
    return np.exp(np.asarray(path))


def _plot_bearing(path, name, t, h, post, propagation, result, detail, column):
    end = detail["current_time_s"] + 1.5 * max(result["rul_95_s"], detail["actual_rul_s"])
    grid = np.linspace(0.0, end, 400)
    paths = _paths(post, propagation, grid)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, h, ".", ms=3, label=f"normalised {column} (blocks of 100 s)")
    ax.fill_between(grid, np.percentile(paths, 5, 0), np.percentile(paths, 95, 0),
                    alpha=0.3, label="latent path, 90 % band")
    ax.plot(grid, np.percentile(paths, 50, 0), lw=1)
    ax.axvline(detail["current_time_s"], color="k", ls=":", label="truncation (now)")
    ax.axvline(detail["current_time_s"] + detail["actual_rul_s"], color="r", ls="--",
               label="actual end of life")
    ax.axvline(detail["current_time_s"] + result["rul_s"], color="g", ls="--",
               label="predicted (point)")
    ax.set(xlabel="time (s)", ylabel=f"{column} / healthy level", title=name, yscale="log")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _plot_population(path, learning, pop, column):
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (name, cols) in enumerate(learning.items()):
        t, h = indicator(cols, column)
        line, = ax.plot(t, h, ".", ms=2, label=name)
        on = float(np.median(pop.samples["onset"][:, i]))
        ax.axvline(on, color=line.get_color(), ls=":", lw=0.8)
    ax.set(xlabel="time (s)", ylabel=f"{column} / healthy level", yscale="log",
           title="learning bearings; dotted: inferred onset (median)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=(
        "RUL of the 11 FEMTO / PRONOSTIA test bearings (IEEE PHM 2012) with the two-stage "
        "population model: the leave-one-bearing-out choice on the six learning bearings, "
        "then the test bearings once, with the baselines. Data from $JAXBEARING_DATA "
        "(default ../shared/data)."))
    p.add_argument("--features", type=pathlib.Path, default=DEFAULT_CSV,
                   help="FEMTO per-snapshot feature table (femto_snapshot_features.csv); "
                        "the spectral table is read from beside it (default: %(default)s)")
    p.add_argument("--out", type=pathlib.Path, default=pathlib.Path(
        "out/femto_rul/results.json"), help="results JSON; the summary and plots go next "
                                           "to it (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed (default: %(default)s)")
    p.add_argument("--samples", type=int, default=500,
                   help="NUTS draws (and warm-up steps) per chain (default: %(default)s)")
    p.add_argument("--chains", type=int, default=4, help="NUTS chains (default: %(default)s)")
    p.add_argument("--bearings", nargs="*", default=None,
                   help="subset of test bearings (default: all 11)")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    p.add_argument("--no-previous", action="store_true",
                   help="skip the previous method's baseline row (it simulates the bearing)")
    p.add_argument("--no-protocol", action="store_true",
                   help="skip the leave-one-bearing-out choice of the shape (most of the "
                        "run: about 100 of 118 min on 2 cores for two candidates); "
                        "the first candidate is used and the report says so")
    p.add_argument("--candidates", nargs="+", choices=CANDIDATES, default=list(CANDIDATES),
                   help="propagation shapes the protocol chooses from; paris-physics: the "
                        "Paris law through each condition's simulated RMS map, on the RMS "
                        "only (default: all three)")
    p.add_argument("--indicators", nargs="+", default=list(INDICATORS),
                   help="indicator columns the protocol chooses from; 'best' is the "
                        "spectral table's best-ranked rising column on the learning bearings "
                        "(default: %(default)s)")
    p.add_argument("--no-cut-row", action="store_true",
                   help="skip the row of the truncation model the protocol did not choose "
                        "(censored, or a cut at a uniformly random point of the life)")
    p.add_argument("--quick", action="store_true",
                   help="smoke size: 2 test bearings, 1 truncation point, the first "
                        "candidate, 100 draws x 2 chains (overrides --samples, --chains and "
                        "--candidates; also SMOKE_TEST=1)")
    p.add_argument("--target-accept", type=float, default=0.99,
                   help="NUTS target acceptance of the two-stage units (default 0.99: in "
                        "the run of 2026-12-24 no divergence on the 11 test bearings and 17 "
                        "of 144 leave-one-out cases with some; at 0.9, 8 of 11 and most "
                        "cases diverged, in 0.7x the time: 42 against 59 min)")
    p.add_argument("--population-sampler", choices=tuple(SAMPLERS), default="gibbs",
                   help="the population fit's sampler: gibbs (default; shares moved by "
                        "Metropolis-within-Gibbs, dispersed starts) or nuts (NUTS alone "
                        "from the prior median: the README's FEMTO table of 2026-12-24)")
    add_onset_options(p)
    a = p.parse_args()
    r = main(features=a.features, out=a.out, seed=a.seed, draws=a.samples, chains=a.chains,
             bearings=a.bearings, plot=not a.no_plot, quick=a.quick or SMOKE_TEST,
             previous=not a.no_previous, candidates=tuple(a.candidates),
             protocol_run=not a.no_protocol, cut_row=not a.no_cut_row,
             indicators=tuple(a.indicators), target_accept=a.target_accept,
             population_sampler=a.population_sampler,
             onset_cells=None if a.no_onset_move else a.onset_cells)
    print((a.out.parent / "summary.md").read_text())  # the tables, the protocol's among them
