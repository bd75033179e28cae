# %% [markdown]
# # Identification: recovery without the inverse crime, identifiability, and CWRU out of sample
#
# 1. **Recovery.** The "measured" record comes from a deliberately different simulation
#    than the one identification runs: hard contact and spall switches (the search uses
#    the smoothed ones, sharpness 0.05), a 4x finer step (1 us against 4 us), another
#    slip draw, a shaft 0.3 % faster than the search assumes (CWRU's rpm is
#    hand-recorded), real noise (a segment of the CWRU normal-baseline record, 48 kHz,
#    scaled to the CWRU records' signal-to-noise ratio; the search's noise model is
#    white), and the resonance at 3, 6.5 or 11.25 kHz (the template starts at 15 kHz;
#    the swarm starts uniform over 2.1-21 kHz). The envelope band comes from the
#    kurtogram of the measured record (`diagnose`), not from the truth. Five seeds per
#    resonance; each seed draws its own measured record (slip, noise segment),
#    simulation key and swarm. Still shared with the search: the geometry, masses,
#    shaft and pedestal springs and dampers, the load, the fault's kind, width and
#    position, the simulator's code.
# 2. **Identifiability.** At every optimum the Gauss-Newton information and its sandwich
#    covariance (`jb.uncertainty`) predict a standard error per parameter; the scatter of
#    the five seeds' estimates is the check.
# 3. **CWRU, out of sample.** The model is identified on one record at 0 hp (OR007@6,
#    IR007) and then simulated at the speeds of the 1, 2 and 3 hp records, which it never
#    saw: RMS, kurtosis, the fault family's envelope lines and where the vibration energy
#    sits are compared with those records. The normal record has no other load at hand:
#    it is identified on its first half and compared with its second half.
#
#     python experiments/identify_cwru.py --out out/identify_cwru [--quick]
#
# `--quick` (or `SMOKE_TEST=1`) shrinks every size (used by the tests). Each case is
# written to `OUT/cases/` as it finishes; a rerun skips what is there unless `--force`.

# %%
import argparse
import json
import math
import os
import pathlib
import time

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np


matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxbearing as jb  # noqa: E402
from jaxbearing._outputs import save_figure, write_text  # noqa: E402


WIDTH = 0.02  # rad, the spall width: fixed in the search and in the truth
RPM = 1797.0
FS_RECOVERY = 48_000.0
FS_CWRU = 12_000.0
CASES = ((3000.0, 0.06), (6500.0, 0.05), (11250.0, 0.04))  # resonance (Hz), damping ratio
TRUE_KB, TRUE_C, TRUE_DEPTH = 7e9, 2e-6, 3e-6
RPM_ERROR = 0.003  # the truth's shaft runs this much faster than the search assumes
DEFAULT_SNR = 4.0  # used when the CWRU records are not at hand
SNR_RECORDS = ("12k_drive_end/12k_Drive_End_OR007@6_0_130.mat",
               "12k_drive_end/12k_Drive_End_IR007_0_105.mat",
               "12k_drive_end/12k_Drive_End_B007_0_118.mat")
NORMAL = "normal_baseline/normal_0_97.mat"
# Identified at 0 hp, then compared at the other loads.
FAMILIES = {
    "outer_race": ("12k_drive_end/12k_Drive_End_OR007@6_{}_{}.mat", (130, 131, 132, 133)),
    "inner_race": ("12k_drive_end/12k_Drive_End_IR007_{}_{}.mat", (105, 106, 107, 108)),
}
FAULT = {"outer_race": jb.OuterRaceFault, "inner_race": jb.InnerRaceFault}
ORDER = {"outer_race": "bpfo", "inner_race": "bpfi"}

FULL = {"particles": 16, "iterations": 12, "refine": 10, "starts": 3, "duration_recovery": 0.1,
        "measured_recovery": 0.5, "duration_cwru": 0.2, "compare": 1.0, "seeds": 5,
        "cases": len(CASES), "loads": (1, 2, 3)}
QUICK = {"particles": 4, "iterations": 1, "refine": 1, "starts": 2, "duration_recovery": 0.05,
         "measured_recovery": 0.4, "duration_cwru": 0.1, "compare": 0.4, "seeds": 1,
         "cases": 1, "loads": (1,)}


def _template(geometry, kind):
    faults = (FAULT[kind](width=WIDTH, depth=5e-6),) if kind in FAULT else ()
    return jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry), faults,
                           jb.Smoothing(0.05))


def _names(template):
    return [n for n in jb.identification._identify.DEFAULT_FREE
            if template.faults or n != "depth"]


def _derived(problem, x):
    params = problem.model_at(jnp.asarray(x)).params
    return (float(jb.identification.resonance_hz(params)),
            float(jb.identification.damping_ratio(params)))


def _cached(out, name, force, compute):
    path = out / "cases" / f"{name}.json"
    if path.exists() and not force:
        return json.loads(path.read_text())
    t0 = time.perf_counter()
    value = compute()
    value["wall_s"] = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, json.dumps(value, indent=2, default=float))
    return value


# %% [markdown]
# ## The signal-to-noise ratio of the CWRU records
# Everything in a CWRU fault record that a healthy bearing also makes counts as noise.
# With $R$ the ratio of a fault record's RMS to the normal record's (0 hp, decimated to
# the fault records' 12 kHz), the fault's own RMS over the noise's is
# $\sqrt{R^2 - 1}$; the median over the outer-race, inner-race and ball records at 0 hp.

# %%
def _normal_12k(data):
    rec = jb.load_cwru(data / "cwru" / NORMAL)
    return np.asarray(jb.decimate(jnp.asarray(rec.signal), int(rec.fs // FS_CWRU))), rec


def cwru_snr(data):
    try:
        normal, _ = _normal_12k(data)
        ratios = [float(np.std(jb.load_cwru(data / "cwru" / rel).signal) / np.std(normal))
                  for rel in SNR_RECORDS]
    except (OSError, ValueError):
        return DEFAULT_SNR, None
    return float(np.median([math.sqrt(max(r * r - 1.0, 0.0)) for r in ratios])), ratios


def noise_segment(data, n, seed, rng_key):
    """`n` samples of measured noise at 48 kHz, zero mean and unit RMS: a segment of the
    CWRU normal-baseline record (native 48 kHz), a different one per seed. White noise
    where the record is not at hand."""
    try:
        x = np.asarray(jb.load_cwru(data / "cwru" / NORMAL).signal, dtype=float)
    except (OSError, ValueError):
        return np.asarray(jax.random.normal(rng_key, (n,))), "white (CWRU normal not at hand)"
    start = (seed * n) % max(x.size - n, 1)
    piece = x[start:start + n] - np.mean(x[start:start + n])
    return piece / np.std(piece), f"CWRU normal_0 samples {start}-{start + n}"


# %% [markdown]
# ## Recovery
# %%
def recovery_case(f0, zeta, seed, snr, sizes, data):
    geometry = jb.get_bearing("cwru-6205-de")
    params = jb.ModelParameters.from_dict(
        {"kb": TRUE_KB, "c": TRUE_C},
        base=jb.ModelParameters.for_bearing(geometry).with_resonance(f0, zeta))
    truth_model = jb.BearingModel(geometry, params,
                                  (jb.OuterRaceFault(width=WIDTH, depth=TRUE_DEPTH),),
                                  jb.Smoothing(hard=True))
    op = jb.OperatingConditions.from_rpm(RPM)
    k_meas, k_noise, k_prob, k_swarm = jax.random.split(jax.random.key(1000 + seed), 4)
    clean = jb.simulate(truth_model, jb.OperatingConditions.from_rpm(RPM * (1 + RPM_ERROR)),
                        duration=sizes["measured_recovery"],
                        fs=FS_RECOVERY, key=k_meas, config=jb.SimulationConfig(dt_max=1e-6))
    if not bool(clean.ok):
        raise RuntimeError(f"the truth's simulation failed: {clean.result}")
    a = np.asarray(clean.acceleration_g)
    noise_g = float(np.std(a)) / snr
    unit_noise, noise_source = noise_segment(data, a.size, seed, k_noise)
    measured = a + noise_g * unit_noise
    diag = jb.diagnose(measured, FS_RECOVERY, RPM / 60, geometry)
    template = _template(geometry, "outer_race")
    problem = jb.make_problem(template, op, measured, FS_RECOVERY, band=diag.band_hz,
                              target_hz=float(geometry.bpfo(RPM / 60)),
                              names=_names(template), duration=sizes["duration_recovery"],
                              key=k_prob)
    result = jb.identify(problem, key=k_swarm, n_particles=sizes["particles"],
                         n_iterations=sizes["iterations"], refine_steps=sizes["refine"],
                         n_starts=sizes["starts"])
    truth = {"kr": float(params.kr), "cr": float(params.cr), "kb": TRUE_KB, "c": TRUE_C,
             "depth": TRUE_DEPTH, "noise": noise_g * jb.G}  # the noise: see below
    x = [result.parameters[n] for n in problem.names]
    f_found, zeta_found = _derived(problem, x)
    f_true, zeta_true = _derived(problem, [truth[n] for n in problem.names])
    truth["noise"] = noise_g * jb.G  # the added noise's RMS (m/s^2), all frequencies
    unc = result.uncertainty
    return {
        "f0": f0, "zeta": zeta, "seed": seed, "band_hz": list(diag.band_hz),
        "noise_source": noise_source, "rpm_true": RPM * (1 + RPM_ERROR), "rpm_search": RPM,
        "diagnosis": diag.fault, "truth": truth, "identified": result.parameters,
        "swarm": result.swarm_parameters,
        "resonance_hz": {"true": f_true, "identified": f_found},
        "damping_ratio": {"true": zeta_true, "identified": zeta_found},
        "loss_swarm": result.loss_swarm, "loss_refined": result.loss_refined,
        # The truth's noise is measured, not white: no white-noise level is "true". The
        # loss at the true model parameters takes the identified noise level.
        "loss_at_truth": float(problem.loss(jnp.asarray(
            [result.parameters[n] if n == "noise" else truth[n] for n in problem.names]))),
        "simulations": result.simulations, "uncertainty": unc.to_dict(),
    }


def recovery_table(cases, names):
    """Per resonance: the scatter of the seeds' estimates (their standard deviation)
    against the predicted standard error (root mean square over seeds, an unconstrained
    one counting as infinite), in decades for the log-scale parameters; the mean error
    against the truth (bias) and the root-mean-square error against the truth (bias and
    scatter together) beside it. `agrees`, `agrees_rmse`: within a factor 2.

    The sandwich counts every residual the model leaves as scatter, the misfit of a
    model that cannot be exact included, so it predicts the error against the truth
    rather than the seeds' scatter alone when the misfit dominates."""
    by_case = {}
    for c in cases:
        by_case.setdefault((c["f0"], c["zeta"]), []).append(c)
    check = []
    for (f0, zeta), rows in by_case.items():
        entry = {"f0": f0, "zeta": zeta, "seeds": len(rows), "parameters": {}}
        quantities = {n: ([math.log10(r["identified"][n]) for r in rows],
                          [math.log10(r["truth"][n]) for r in rows],
                          [r["uncertainty"]["standard_error"][n] for r in rows])
                      for n in names}
        for q in ("resonance_hz", "damping_ratio"):
            quantities[q] = ([r[q]["identified"] for r in rows], [r[q]["true"] for r in rows],
                             [r["uncertainty"]["derived"][q]["standard_error"] for r in rows])
        for q, (values, truths, pred) in quantities.items():
            pred = [math.inf if p is None else p for p in pred]
            scatter = float(np.std(values, ddof=1)) if len(values) > 1 else math.nan
            predicted = float(np.sqrt(np.mean(np.square(pred))))
            ratio = scatter / predicted if predicted > 0 else math.nan
            rmse = float(np.sqrt(np.mean(np.square(np.subtract(values, truths)))))
            bias = float(np.mean(np.subtract(values, truths)))
            if q == "noise":  # a white level against a coloured record's RMS: no truth
                rmse = bias = math.nan
            rmse_ratio = rmse / predicted if predicted > 0 else math.nan
            entry["parameters"][q] = {
                "scatter": scatter, "predicted": predicted, "ratio": ratio,
                "bias": bias, "rmse": rmse,
                "rmse_ratio": rmse_ratio,
                "agrees": bool(0.5 <= ratio <= 2.0) if math.isfinite(ratio) else False,
                "agrees_rmse": bool(0.5 <= rmse_ratio <= 2.0)
                if math.isfinite(rmse_ratio) else False}
        check.append(entry)
    return check


# %% [markdown]
# ## CWRU: identify at 0 hp, compare at 1-3 hp
# %%
def _lines(x, fs, band, freq, harmonics=3):
    f, ses = jb.squared_envelope_spectrum(jnp.asarray(x), fs, band)
    df = float(f[1] - f[0])
    return [float(jb.amplitude_at(f, ses, h * freq, max(0.01 * h * freq, 1.5 * df)))
            for h in range(1, harmonics + 1)]


def _centroid(x, fs):
    nperseg = 256
    lp = jb.welch_log_psd(jnp.asarray(x), nperseg)
    mask = tuple(np.nonzero((np.fft.rfftfreq(nperseg, 1 / fs) >= 200)
                            & (np.fft.rfftfreq(nperseg, 1 / fs) <= 0.45 * fs))[0].tolist())
    return float(jb.identification._loss.spectral_moments(lp, fs, nperseg, mask)[0])


def compare_record(measured, simulated, fs, fr, geometry, kind):
    """Out-of-sample errors of the simulated record against the measured one: RMS and
    kurtosis (relative), the fault family's first three envelope lines in the measured
    record's kurtogram band (dB, simulated over measured), the spectral centroid
    (relative) and both kurtogram bands."""
    d_meas = jb.diagnose(measured, fs, fr, geometry)
    d_sim = jb.diagnose(simulated, fs, fr, geometry)
    out = {
        "rms_g": [float(np.std(measured)), float(np.std(simulated))],
        "kurtosis": [float(jb.kurtosis(jnp.asarray(measured))),
                     float(jb.kurtosis(jnp.asarray(simulated)))],
        "centroid_hz": [_centroid(measured, fs), _centroid(simulated, fs)],
        "band_hz": [list(d_meas.band_hz), list(d_sim.band_hz)],
        "diagnosis": [d_meas.fault, d_sim.fault],
    }
    out["rms_error"] = out["rms_g"][1] / out["rms_g"][0] - 1
    out["kurtosis_error"] = out["kurtosis"][1] / out["kurtosis"][0] - 1
    out["centroid_error"] = out["centroid_hz"][1] / out["centroid_hz"][0] - 1
    if kind in ORDER:
        freq = float(getattr(geometry, ORDER[kind])(fr))
        m = _lines(measured, fs, d_meas.band_hz, freq)
        s = _lines(simulated, fs, d_meas.band_hz, freq)
        out["lines_db"] = [10 * math.log10(b / a) for a, b in zip(m, s)]
    return out


def _identify_record(x, fs, rpm, geometry, kind, sizes, key):
    diag = jb.diagnose(x, fs, rpm / 60, geometry)
    template = _template(geometry, kind)
    target = float(getattr(geometry, ORDER.get(kind, "bpfo"))(rpm / 60))
    k_prob, k_swarm = jax.random.split(key)
    problem = jb.make_problem(template, jb.OperatingConditions.from_rpm(rpm), x, fs,
                              band=diag.band_hz, target_hz=target, names=_names(template),
                              duration=sizes["duration_cwru"], key=k_prob)
    result = jb.identify(problem, key=k_swarm, n_particles=sizes["particles"],
                         n_iterations=sizes["iterations"], refine_steps=sizes["refine"],
                         n_starts=sizes["starts"])
    model = problem.model_at(jnp.asarray([result.parameters[n] for n in problem.names]))
    return problem, result, model


def _simulate_like(model, rpm, noise, n, fs, key):
    sig = jb.simulate(model, jb.OperatingConditions.from_rpm(rpm), duration=n / fs, fs=fs,
                      key=key, noise_std=noise, config=jb.SimulationConfig(dt_max=4e-6))
    if not bool(sig.ok):
        raise RuntimeError(f"the identified model's simulation failed: {sig.result}")
    return np.asarray(sig.acceleration_g)


def cwru_family(data, kind, sizes, seed):
    pattern, numbers = FAMILIES[kind]
    loads = (0, *sizes["loads"])
    recs = {hp: jb.load_cwru(data / "cwru" / pattern.format(hp, numbers[hp])) for hp in loads}
    geometry = jb.get_bearing(recs[0].bearing)
    k_id, k_sim = jax.random.split(jax.random.key(seed))
    n = int(sizes["compare"] * FS_CWRU)
    problem, result, model = _identify_record(recs[0].signal, FS_CWRU, recs[0].rpm,
                                              geometry, kind, sizes, k_id)
    noise = result.parameters.get("noise", 0.0)
    rows = {}
    for hp, k in zip(loads, jax.random.split(k_sim, len(loads))):
        rec = recs[hp]
        sim = _simulate_like(model, rec.rpm, noise, n, FS_CWRU, k)
        rows[str(hp)] = {"record": pathlib.Path(pattern.format(hp, numbers[hp])).name,
                         "rpm": rec.rpm,
                         "in_sample": hp == 0,
                         **compare_record(rec.signal[:n], sim, FS_CWRU, rec.rpm / 60,
                                          geometry, kind)}
        if hp:
            # The baseline a model must beat: the 0 hp record itself as the prediction
            # (its second stretch, so that it is not the fitted samples).
            rows[str(hp)]["baseline_0hp"] = compare_record(
                rec.signal[:n], recs[0].signal[-n:], FS_CWRU, rec.rpm / 60, geometry, kind)
    f_res, zeta = _derived(problem, [result.parameters[nm] for nm in problem.names])
    return {"kind": kind, "identified": result.parameters, "resonance_hz": f_res,
            "damping_ratio": zeta, "loss_swarm": result.loss_swarm,
            "loss_refined": result.loss_refined, "simulations": result.simulations,
            "uncertainty": result.uncertainty.to_dict(), "loads": rows}


def cwru_normal(data, sizes, seed):
    x, rec = _normal_12k(data)
    half = x.size // 2
    first, second = x[:half], x[half:]
    geometry = jb.get_bearing(rec.bearing)
    k_id, k_sim = jax.random.split(jax.random.key(seed))
    problem, result, model = _identify_record(first, FS_CWRU, rec.rpm, geometry, "normal",
                                              sizes, k_id)
    n = int(sizes["compare"] * FS_CWRU)
    sim = _simulate_like(model, rec.rpm, result.parameters.get("noise", 0.0), n, FS_CWRU,
                         k_sim)
    f_res, zeta = _derived(problem, [result.parameters[nm] for nm in problem.names])
    return {"kind": "normal", "identified": result.parameters, "resonance_hz": f_res,
            "damping_ratio": zeta, "loss_swarm": result.loss_swarm,
            "loss_refined": result.loss_refined, "simulations": result.simulations,
            "uncertainty": result.uncertainty.to_dict(),
            "loads": {"first half (fitted)": {"rpm": rec.rpm, "in_sample": True,
                                              **compare_record(first[:n], sim, FS_CWRU,
                                                               rec.rpm / 60, geometry,
                                                               "normal")},
                      "second half": {"rpm": rec.rpm, "in_sample": False,
                                      **compare_record(second[:n], sim, FS_CWRU,
                                                       rec.rpm / 60, geometry, "normal")}}}


# %% [markdown]
# ## Report
# %%
def _report(snr, snr_ratios, cases, check, cwru, sizes):
    lines = [f"Sizes: {sizes['particles']} particles x {sizes['iterations']} iterations, "
             f"{sizes['refine']} Levenberg-Marquardt steps from each of {sizes['starts']} starts; "
             "recovery simulations of "
             f"{sizes['duration_recovery']} s at 48 kHz, CWRU {sizes['duration_cwru']} s at "
             "12 kHz.", "",
             f"Noise of the recovery records: signal-to-noise ratio (RMS) {snr:.2f}"
             + (f" (CWRU ratios {', '.join(f'{r:.2f}' for r in snr_ratios)})"
                if snr_ratios else " (default: CWRU records not at hand)"), "",
             "Recovery (measured: hard switches, 1 us step, its own slip draw, a segment of "
             "the CWRU normal record as noise, the shaft 0.3 % faster than assumed; band "
             "from the kurtogram):", "",
             "| resonance (Hz) | seed | band (Hz) | f found (err) | zeta true -> found | "
             "kb err | c err | depth err | white noise found / real noise RMS (m/s^2) | "
             "loss found / at truth | at a bound |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cases:
        t, i = c["truth"], c["identified"]
        f_t, f_i = c["resonance_hz"]["true"], c["resonance_hz"]["identified"]
        lines.append(
            f"| {f_t:.0f} | {c['seed']} | {c['band_hz'][0]:.0f}-{c['band_hz'][1]:.0f} | "
            f"{f_i:.0f} ({100 * (f_i / f_t - 1):+.1f} %) | "
            f"{c['damping_ratio']['true']:.3f} -> {c['damping_ratio']['identified']:.3f} | "
            + " | ".join(f"{100 * (i[n] / t[n] - 1):+.0f} %" for n in ("kb", "c", "depth"))
            + f" | {i['noise']:.3g} / {t['noise']:.3g}"
            + f" | {c['loss_refined']:.4f} / {c['loss_at_truth']:.4f} | "
            + (", ".join(f"{n} ({side})" for n, side in
                         c["uncertainty"].get("at_bound", {}).items()) or "-") + " |")
    errs = [abs(c["resonance_hz"]["identified"] / c["resonance_hz"]["true"] - 1)
            for c in cases]
    within = sum(e <= 0.05 for e in errs)
    lines += ["", f"Resonance within 5 %: {within} of {len(cases)} cases; largest error "
              f"{100 * max(errs):.2f} %.", "",
              "Identifiability: scatter (standard deviation) of the seeds' estimates against "
              "the predicted standard error (root mean square over seeds); decades for log10 "
              "parameters, Hz and 1 for the derived ones; bias: the seeds' mean error "
              "against the truth:", "",
              "| resonance (Hz) | quantity | predicted | scatter | scatter / predicted | "
              "bias | RMS error | RMS error / predicted |",
              "|---|---|---|---|---|---|---|---|"]

    def ratio_text(value, agrees):
        return (f"{value:.2f}{'' if agrees else ' (not within 2x)'}"
                if math.isfinite(value) else "-")

    for e in check:
        for q, v in e["parameters"].items():
            lines.append(f"| {e['f0']:.0f} | {q} | {v['predicted']:.3g} | {v['scatter']:.3g} | "
                         f"{ratio_text(v['ratio'], v['agrees'])} | "
                         + (f"{v['bias']:+.3g} | {v['rmse']:.3g} | "
                            f"{ratio_text(v['rmse_ratio'], v['agrees_rmse'])} |"
                            if math.isfinite(v["rmse"]) else "- | - | - |"))
    for key, what in (("agrees", "scatter"), ("agrees_rmse", "RMS error")):
        agree = [(q, v[key]) for e in check for q, v in e["parameters"].items()
                 if key == "agrees" or math.isfinite(v["rmse"])]
        lines += ["", f"{what} within a factor 2 of the predicted error: " + ", ".join(
            f"{q} {sum(a for qq, a in agree if qq == q)}/{len(check)}"
            for q in dict.fromkeys(q for q, _ in agree)) + " (resonances)."]
    lines += ["", "CWRU (identified on the 0 hp record; the other rows are out of sample):",
              "", "| record | load | rpm | RMS err | kurtosis err | lines 1-3x (dB, sim/meas) "
              "| centroid err | kurtogram band meas / sim (Hz) |",
              "|---|---|---|---|---|---|---|---|"]
    def row(kind, load, r, label):
        lines_db = ", ".join(f"{v:+.1f}" for v in r["lines_db"]) if "lines_db" in r \
            else "-"
        bm, bs = r["band_hz"]
        return (f"| {kind} | {load}{label} | {r['rpm']:.0f} | {100 * r['rms_error']:+.0f} % | "
                f"{100 * r['kurtosis_error']:+.0f} % | {lines_db} | "
                f"{100 * r['centroid_error']:+.0f} % | {bm[0]:.0f}-{bm[1]:.0f} / "
                f"{bs[0]:.0f}-{bs[1]:.0f} |")

    for kind, fam in cwru.items():
        for load, r in fam["loads"].items():
            fitted = " (fitted)" if r["in_sample"] and kind != "normal" else ""
            lines.append(row(kind, load, r, fitted))
            if "baseline_0hp" in r:
                lines.append(row(kind, load, {**r["baseline_0hp"], "rpm": r["rpm"]},
                                 " baseline: the 0 hp record"))
    lines += ["", "Identified on CWRU:", "",
              "| record | resonance (Hz) | damping ratio | sloppy combinations |",
              "|---|---|---|---|"]
    for kind, fam in cwru.items():
        lines.append(f"| {kind} | {fam['resonance_hz']:.0f} | {fam['damping_ratio']:.3f} | "
                     f"{'; '.join(fam['uncertainty']['sloppy']) or '-'} |")
    return "\n".join(lines) + "\n"


def _figure(cases, cwru, out):
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
    for c in cases:
        f_t, f_i = c["resonance_hz"]["true"], c["resonance_hz"]["identified"]
        se = c["uncertainty"]["derived"]["resonance_hz"]["standard_error"]
        se = f_t if se is None else se  # unconstrained: a bar of 100 %
        ax0.errorbar(f_t / 1e3 * (1 + 0.01 * (c["seed"] - 2)), 100 * (f_i / f_t - 1),
                     yerr=100 * 1.96 * se / f_t, fmt="o", ms=4, color="tab:blue")
    ax0.axhspan(-5, 5, color="0.9", label="goal: within 5 %")
    ax0.axhline(0, color="k", lw=0.8)
    ax0.set_xlabel("true resonance (kHz; seeds offset)")
    ax0.set_ylabel("resonance error (%), bars: 95 % predicted")
    ax0.set_title("recovery without the inverse crime")
    ax0.legend(fontsize=8)
    labels, values = [], []
    for kind, fam in cwru.items():
        for load, r in fam["loads"].items():
            labels.append(f"{kind.split('_')[0]} {load}")
            values.append((100 * r["rms_error"], 100 * r["kurtosis_error"],
                           100 * r["centroid_error"]))
    values = np.asarray(values).reshape(-1, 3)
    pos = np.arange(len(labels))
    for j, name in enumerate(("RMS", "kurtosis", "spectral centroid")):
        ax1.bar(pos + (j - 1) * 0.27, values[:, j], width=0.27, label=name)
    ax1.set_xticks(pos, labels, rotation=45, ha="right", fontsize=7)
    ax1.axhline(0, color="k", lw=0.8)
    ax1.set_ylabel("simulated / measured - 1 (%)")
    ax1.set_title("CWRU: identified at 0 hp (and first half), compared elsewhere")
    ax1.legend(fontsize=8)
    save_figure(fig, out / "identification.png", dpi=100)
    plt.close(fig)


def main(*, data=pathlib.Path("../shared/data"), out=pathlib.Path("out/identify_cwru"),
         quick=None, force=False, plot=True):
    jax.config.update("jax_enable_x64", True)
    if quick is None:
        quick = os.environ.get("SMOKE_TEST") == "1"
    sizes = dict(QUICK if quick else FULL)
    out.mkdir(parents=True, exist_ok=True)
    data = pathlib.Path(data)
    snr, snr_ratios = cwru_snr(data)
    cases = []
    for f0, zeta in CASES[:sizes["cases"]]:
        for seed in range(sizes["seeds"]):
            cases.append(_cached(out, f"recovery_{f0:.0f}_{seed}", force,
                                 lambda: recovery_case(f0, zeta, seed, snr, sizes, data)))
            print(f"recovery {f0:.0f} Hz seed {seed}: "
                  f"{cases[-1]['resonance_hz']['identified']:.0f} Hz", flush=True)
    names = list(cases[0]["identified"])
    check = recovery_table(cases, names)
    cwru = {}
    for i, kind in enumerate(FAMILIES if not quick else ("outer_race",)):
        cwru[kind] = _cached(out, f"cwru_{kind}", force,
                             lambda: cwru_family(data, kind, sizes, 10 + i))
        print(f"cwru {kind}: {cwru[kind]['resonance_hz']:.0f} Hz", flush=True)
    if not quick:
        cwru["normal"] = _cached(out, "cwru_normal", force,
                                 lambda: cwru_normal(data, sizes, 20))
    if plot:
        _figure(cases, cwru, out)
    result = {"sizes": sizes, "snr": snr, "snr_ratios": snr_ratios, "recovery": cases,
              "identifiability": check, "cwru": cwru, "version": jb.__version__}
    write_text(out / "results.json", json.dumps(result, indent=2, default=float))
    write_text(out / "results.md", _report(snr, snr_ratios, cases, check, cwru, sizes))
    return result


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(
        description="Identification: recovery of known parameters from a deliberately "
                    "different simulation, identifiability, and CWRU out of sample.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")),
                    help="data folder holding cwru/")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/identify_cwru"),
                    help="output folder")
    ap.add_argument("--quick", action="store_true",
                    help="smoke sizes (also SMOKE_TEST=1): one case, one seed, one record")
    ap.add_argument("--force", action="store_true", help="recompute cached cases")
    a = ap.parse_args()
    main(data=a.data, out=a.out, quick=a.quick or None, force=a.force)
    print((a.out / "results.md").read_text())
