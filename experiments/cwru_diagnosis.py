# %% [markdown]
# # Diagnosis of every CWRU record: held-out groups, speed robustness, false alarms,
# # a simulated run-up, and simulated against measured signatures
#
# 1. **Held-out groups.** `jaxbearing.diagnose` has one default setting, fixed before
#    these records were scored. To show how a setting chosen on some records predicts
#    others, a small grid of candidates (harmonics 2 or 3; the kurtogram's band alone,
#    with the full band, after minimum entropy deconvolution, or with it; since
#    2026-12-21 the IES and the band search) is scored on one group and the best
#    candidate reported on the other: fit on 0.007" and test on 0.021", the reverse, fit
#    on 0-1 hp and test on 2-3 hp, the reverse. The outer-race faults at 3:00 and 12:00
#    are never used to choose.
# 2. **Speed robustness.** Every record again with its rpm scaled by 0.98, 0.99, 1.01,
#    1.02: how many verdicts change. And the shaft speed from the signal alone
#    (`jb.estimate_shaft_speed` near the nominal speed of the load) against the file's.
# 3. **False alarms.** The record-level alarm rate (min p < alpha/3) on Gaussian noise,
#    on simulated healthy bearings, on phase-randomised surrogates of every record (same
#    spectrum, no cyclostationarity), and on segments of the normal record, against alpha.
# 4. **Variable speed.** Simulated run-ups 20 -> 40 Hz in 2 s, each fault kind, noise at
#    CWRU's signal-to-noise ratio: order-domain diagnosis against the time domain.
# 5. Simulated against measured envelope spectra for an outer- and an inner-race record.
# 6. **Other sensors.** The fault records' fan-end and base-plate channels with the default
#    setting (never used to choose). And where the ball records' lines are: every family
#    tested in every band of the tree (`methods=("band_search",)`), p-values paid for
#    the bands. `--sections sensors` runs only this part.
# 7. **Shaft speed without a guess.** `jb.find_shaft_speed` on every record's three
#    sensors against the shaft's speed, and the drive-end records diagnosed at the speed
#    it finds. `--sections speed` runs only this part.
#
#     python experiments/cwru_diagnosis.py --data ../shared/data --out out/cwru_diagnosis
#
# `--quick` (or `SMOKE_TEST=1`) uses three records, one candidate and small calibration
# sets, and one run-up (outer race) instead of three (used by the tests). Simulations are
# cached in `OUT/cases/`.

# %%
import argparse
import csv
import dataclasses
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
from jaxbearing._outputs import atomic_path, save_figure, write_text  # noqa: E402
from jaxbearing.diagnosis._families import LABELS  # noqa: E402
from jaxbearing.plot import draw_ses_panel, p_text  # noqa: E402


SMOKE_TEST = os.environ.get("SMOKE_TEST") == "1"
COMPARE = ("12k_Drive_End_OR007@6_0_130.mat", "12k_Drive_End_IR007_0_105.mat")
SPALL_IN = 0.007  # CWRU's 0.007 in. EDM faults
CANDIDATES = {  # the first six fixed before any record was scored; the first is the default
    "default (3 harmonics, kurtogram band)": jb.DiagnosisSettings(),
    "2 harmonics, kurtogram band": jb.DiagnosisSettings(harmonics=2),
    "3 harmonics, kurtogram + full band": jb.DiagnosisSettings(
        methods=("kurtogram", "full_band")),
    "2 harmonics, kurtogram + full band": jb.DiagnosisSettings(
        harmonics=2, methods=("kurtogram", "full_band")),
    "3 harmonics, MED then kurtogram band": jb.DiagnosisSettings(methods=("med",)),
    "3 harmonics, kurtogram band + MED": jb.DiagnosisSettings(methods=("kurtogram", "med")),
    # Added 2026-12-21 with the methods (after their totals over all records were seen:
    # race faults 32/32 each, ball 1/8 each): not blind to the labels (POST_HOC).
    "3 harmonics, IES": jb.DiagnosisSettings(methods=("ies",)),
    "3 harmonics, kurtogram band + IES": jb.DiagnosisSettings(methods=("kurtogram", "ies")),
    "3 harmonics, band search": jb.DiagnosisSettings(methods=("band_search",)),
    # Added 2026-12-22 after its verdicts on the 40 drive-end fault records were seen
    # (the default's, in a script of 2026-12-21): not blind either.
    "3 harmonics, DRS then kurtogram band": jb.DiagnosisSettings(drs=True),
}
SPLITS = (  # (name, fit group, test group): predicates on a row
    ("size: fit 0.007\", test 0.021\"", lambda r: r["size_in"] in (0.0, 0.007),
     lambda r: r["size_in"] == 0.021),
    ("size: fit 0.021\", test 0.007\"", lambda r: r["size_in"] in (0.0, 0.021),
     lambda r: r["size_in"] == 0.007),
    ("load: fit 0-1 hp, test 2-3 hp", lambda r: r["load_hp"] <= 1,
     lambda r: r["load_hp"] >= 2),
    ("load: fit 2-3 hp, test 0-1 hp", lambda r: r["load_hp"] >= 2,
     lambda r: r["load_hp"] <= 1),
)
N = 120_000  # every 12 kHz record is cut to 10 s: one length, one compiled program


def _records(data: pathlib.Path) -> list[pathlib.Path]:
    paths = sorted((data / "cwru").glob("*/*.mat"))
    if not paths:
        raise FileNotFoundError(f"no CWRU .mat files under {data / 'cwru'}")
    if SMOKE_TEST:
        keep = {"normal_0_97.mat", *COMPARE}
        paths = [p for p in paths if p.name in keep]
    return paths


def _signal_12k(rec):
    """The record at 12 kHz (the 48 kHz normal baseline decimated by 4), cut to N."""
    x, fs = rec.signal, rec.fs
    if fs == 48_000.0:
        x, fs = np.asarray(jb.decimate(jax.numpy.asarray(x), 4)), 12_000.0
    return x[:N], fs


def load_all(data):
    recs = []
    for path in _records(pathlib.Path(data)):
        rec = jb.load_cwru(path)
        x, fs = _signal_12k(rec)
        # The speed from the signal alone, near the nominal speed of the record's load.
        est = jb.estimate_shaft_speed(x, fs, rec.extra["nominal_rpm"] / 60.0)
        info = {"record": path.name, "number": rec.extra["number"], "rpm": rec.rpm,
                "load_hp": rec.extra["load_hp"], "size_in": rec.extra.get("size_in", 0.0),
                "position": rec.extra.get("position") or "-", "true": rec.label,
                "rpm_from_signal": est.shaft_hz * 60.0,
                "rpm_from_signal_reliable": est.reliable,
                "rpm_from_signal_off_percent": 100 * (est.shaft_hz / rec.shaft_hz - 1)}
        recs.append((path, rec, x, fs, info))
    return recs


def diagnose_all(recs, settings, rpm_factor=1.0):
    rows, results = [], []
    for path, rec, x, fs, info in recs:
        res = jb.diagnose(x, fs, rec.shaft_hz * rpm_factor, jb.get_bearing(rec.bearing),
                          settings)
        true = rec.label
        ev = res.evidence.get(true)
        row = dict(info) | {
            "fs_hz": fs, "predicted": res.fault, "correct": res.fault == true,
            "band_lo_hz": res.band_hz[0], "band_hi_hz": res.band_hz[1],
            "method": res.method, "speed_scale": res.speed_scale,
            "measured_hz": ev["first_line_hz"] if ev else None,
            "theoretical_hz": ev["theoretical_hz"] if ev else None,
            "true_family_speed_scale": ev["speed_scale"] if ev else None,
            "accuracy_percent_thesis": res.accuracy_percent,
        } | {f"p_{k}": v for k, v in res.p_values.items()}
        rows.append(row)
        results.append((path, rec, x, fs, res))
    return rows, results


def _tally(rows):
    out = {}
    for label in LABELS:
        sel = [r for r in rows if r["true"] == label]
        if sel:
            out[label] = [sum(r["correct"] for r in sel), len(sel)]
    return out


def _race_score(rows):
    """What the candidates are ranked by on the fit group: right calls of every label,
    race faults and normal counted first (ball faults are the known hard case)."""
    t = _tally(rows)
    races = sum(t.get(k, [0, 0])[0] for k in ("inner_race", "outer_race", "normal"))
    return (races, t.get("ball", [0, 0])[0])


POST_HOC = ("3 harmonics, IES", "3 harmonics, kurtogram band + IES",
            "3 harmonics, band search", "3 harmonics, DRS then kurtogram band")


def held_out(recs, candidates):
    """Every candidate on every record, then per split the candidate best on the fit group
    scored on the test group (the @3 and @12 outer-race records never enter a fit)."""
    by_candidate, results = {}, None
    for name, settings in candidates.items():
        t0 = time.perf_counter()
        rows, res = diagnose_all(recs, settings)
        by_candidate[name] = rows
        results = results or res  # the first candidate's (the default)
        print(f"  candidate {name}: {time.perf_counter() - t0:.0f} s", flush=True)
    off_zone = lambda r: r["position"] in ("3:00", "12:00")  # noqa: E731
    splits = []
    for split, fit, test in SPLITS:
        fit_score = {n: _race_score([r for r in rows if fit(r) and not off_zone(r)])
                     for n, rows in by_candidate.items()}
        chosen = max(fit_score, key=fit_score.get)  # ties: the first (the default)
        blind = max((n for n in fit_score if n not in POST_HOC), key=fit_score.get)
        test_rows = [r for r in by_candidate[chosen] if test(r) and not off_zone(r)]
        fit_rows = [r for r in by_candidate[chosen] if fit(r) and not off_zone(r)]
        blind_test = [r for r in by_candidate[blind] if test(r) and not off_zone(r)]
        best = fit_score[chosen]
        splits.append({"split": split, "chosen": chosen, "chosen_among_the_first_six": blind,
                       "fit_scores": {n: list(v) for n, v in fit_score.items()},
                       "tied_with_the_chosen": [n for n, v in fit_score.items()
                                                if v == best and n != chosen],
                       "test_of_the_first_six_choice": _tally(blind_test),
                       "fit": _tally(fit_rows),
                       "test": _tally(test_rows)})
    default = next(iter(candidates))
    rows = by_candidate[default]
    groups = {}
    for name, pred in (
            ('0.007" @6:00, inner, ball', lambda r: r["size_in"] == 0.007 and not off_zone(r)),
            ('0.021" @6:00, inner, ball', lambda r: r["size_in"] == 0.021 and not off_zone(r)),
            ("0-1 hp", lambda r: r["load_hp"] <= 1 and not off_zone(r)),
            ("2-3 hp", lambda r: r["load_hp"] >= 2 and not off_zone(r)),
            ("outer race @3:00 (never fitted)", lambda r: r["position"] == "3:00"),
            ("outer race @12:00 (never fitted)", lambda r: r["position"] == "12:00"),
            ("normal", lambda r: r["true"] == "normal")):
        groups[name] = _tally([r for r in rows if pred(r)])
    return by_candidate, splits, groups, results


def speed_robustness(recs, settings, reference_rows, factors=(0.98, 0.99, 1.01, 1.02)):
    changed = {}
    for f in factors:
        rows, _ = diagnose_all(recs, settings, rpm_factor=f)
        changed[f] = [r["record"] for r, ref in zip(rows, reference_rows)
                      if r["predicted"] != ref["predicted"]]
    return changed


def _alarm_rates(p_rows, alphas=(0.01, 0.05, 0.1)):
    p = np.asarray(p_rows)  # (records, 3)
    return {str(a): float(np.mean(p.min(axis=1) < a / 3)) for a in alphas} | {
        "n": int(p.shape[0])}


def false_alarms(recs, settings, out, key, sizes):
    """Alarm rates against alpha on signals with no fault line."""
    rng = np.random.default_rng(0)
    geometry = jb.get_bearing("cwru-6205-de")
    fs, fr = 12_000.0, 1797 / 60
    table = {}
    p = [list(jb.diagnose(rng.normal(size=sizes["noise_n"]), fs, fr, geometry,
                          settings).p_values.values()) for _ in range(sizes["noise"])]
    table["Gaussian noise (2 s)"] = _alarm_rates(p)
    sims = _healthy_simulations(out, key, sizes["healthy"], fs)
    normal_g = 0.074  # the CWRU normal baseline's drive-end RMS (g), MANIFEST
    for name, noise in (("noise at the CWRU normal record's RMS, 0.074 g", normal_g * 9.81),
                        ("noise at 1/4 of its own RMS", None)):
        p = []
        for x in sims:
            std = np.std(x) / 4 if noise is None else noise
            p.append(list(jb.diagnose(x + rng.normal(size=x.size) * std, fs, fr, geometry,
                                      settings).p_values.values()))
        table[f"simulated healthy bearing (1 s), {name}"] = _alarm_rates(p)
    p = []
    for _, rec, x, fs_r, _ in recs:
        spec = np.fft.rfft(x)
        for _ in range(sizes["surrogates"]):
            phase = np.exp(2j * np.pi * rng.random(spec.size))
            phase[0] = phase[-1] = 1.0
            sur = np.fft.irfft(np.abs(spec) * phase, x.size)
            p.append(list(jb.diagnose(sur, fs_r, rec.shaft_hz, jb.get_bearing(rec.bearing),
                                      settings).p_values.values()))
    table["phase-randomised surrogates of every record (10 s)"] = _alarm_rates(p)
    normal = [r for r in recs if r[1].label == "normal"]
    if normal:
        _, rec, x, fs_r, _ = normal[0]
        seg = int(1.0 * fs_r)
        p = [list(jb.diagnose(x[i:i + seg], fs_r, rec.shaft_hz, geometry,
                              settings).p_values.values())
             for i in range(0, x.size - seg + 1, seg)]
        table["normal baseline, 1 s segments"] = _alarm_rates(p)
    return table


def _healthy_simulations(out, key, count, fs):
    """Healthy bearings at 1797 rpm, 1 s, each its own slip draw, resonance at 3.5 kHz (so
    that 12 kHz resolves its ringing), without noise (m/s^2)."""
    path = out / "cases" / f"healthy_clean_{count}.npz"
    if path.exists():
        return list(np.load(path)["x"])
    model = jb.BearingModel(jb.get_bearing("cwru-6205-de"),
                            jb.ModelParameters.for_bearing(jb.get_bearing("cwru-6205-de"))
                            .with_resonance(3500.0), ())
    xs = []
    for k in jax.random.split(key, count):
        sig = jb.simulate(model, jb.OperatingConditions.from_rpm(1797), duration=1.0, fs=fs,
                          key=k)
        xs.append(np.asarray(sig.acceleration))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        np.savez(tmp, x=np.array(xs))
    return xs


def run_ups(out, key, duration, kinds=("outer_race", "inner_race", "ball")):
    """A run-up 20 -> 40 Hz for each fault kind of `kinds`, resonance 3.5 kHz, noise at
    1/4 RMS: order-domain and time-domain (at the mean speed) diagnoses."""
    fs = 12_000.0
    geometry = jb.get_bearing("cwru-6205-de")
    params = jb.ModelParameters.for_bearing(geometry).with_resonance(3500.0)
    faults = {"outer_race": jb.OuterRaceFault(width=0.03, depth=5e-6),
              "inner_race": jb.InnerRaceFault(width=0.03, depth=5e-6),
              "ball": jb.BallFault(width=0.1, depth=5e-6)}
    ramp = jb.OperatingConditions.ramp(20.0, 40.0, 0.0, duration)
    rows, signals = [], {}
    rng = np.random.default_rng(2)
    keys = dict(zip(faults, jax.random.split(key, len(faults))))  # a kind keeps its key
    for label, fault in ((k, faults[k]) for k in kinds):
        k = keys[label]
        path = out / "cases" / f"runup_{label}_{duration:g}s.npz"
        if path.exists():
            d = np.load(path)
            a, angle = d["a"], d["angle"]
        else:
            sig = jb.simulate(jb.BearingModel(geometry, params, (fault,)), ramp,
                              duration=duration, fs=fs, key=k)
            a = np.asarray(sig.acceleration)
            a = a + rng.normal(size=a.size) * np.std(a) / 4
            angle = np.asarray(ramp.shaft_angle(sig.t))
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                np.savez(tmp, a=a, angle=angle)
        order = jb.diagnose_order_domain(a, fs, angle, geometry)
        mean_hz = order.shaft_hz
        timed = jb.diagnose(a, fs, mean_hz, geometry)
        rows.append({"fault": label, "order_domain": order.fault,
                     "order_p": order.p_values[label],
                     "order_line": order.evidence[label]["first_line_order"],
                     "theory_order": order.evidence[label]["theoretical_order"],
                     "time_domain": timed.fault, "time_p": timed.p_values[label]})
        signals[label] = (a, angle, order)
    return rows, signals, fs


def simulate_like(rec: jb.Recording, band, duration, key):
    """The dynamics core at the record's speed, with the CWRU spall size and the model's
    resonance at the centre of the measured band."""
    geometry = jb.get_bearing(rec.bearing)
    race_radius = (float(geometry.pitch_diameter) + {"outer_race": 1, "inner_race": -1}[
        rec.label] * float(geometry.ball_diameter)) / 2
    width = SPALL_IN * 0.0254 / race_radius
    fault = {"outer_race": jb.OuterRaceFault, "inner_race": jb.InnerRaceFault}[rec.label](
        width=width, depth=0.011 * 0.0254)
    params = jb.ModelParameters.for_bearing(geometry).with_resonance(0.5 * sum(band))
    model = jb.BearingModel(geometry, params, (fault,))
    return jb.simulate(model, jb.OperatingConditions.from_rpm(rec.rpm), duration=duration,
                       fs=rec.fs, key=key)


def _tally_text(t):
    return ", ".join(f"{k.replace('_race', '')} {v[0]}/{v[1]}" for k, v in t.items())


def other_sensors(recs, settings, channels=("FE", "BA")):
    """Every record's fan-end and base-plate channels (the fault is in the drive-end
    bearing, so its geometry; the normal record has no base-plate channel), with the
    default setting: another sensor and transfer path, never used to choose anything."""
    table, rows = {}, []
    for channel in channels:
        chan_rows = []
        for path, rec, _, _, info in recs:
            try:
                other = jb.load_cwru(path, channel=channel)
            except ValueError:  # the normal record has no BA channel
                continue
            x, fs = _signal_12k(other)
            res = jb.diagnose(x, fs, rec.shaft_hz, jb.get_bearing(rec.bearing), settings)
            chan_rows.append(dict(info) | {"channel": channel, "predicted": res.fault,
                                           "correct": res.fault == rec.label}
                             | {f"p_{k}": v for k, v in res.p_values.items()})
        table[channel] = _tally(chan_rows)
        rows += chan_rows
    return table, rows


def band_search_evidence(recs, settings):
    """Which families' lines exist anywhere in the tree's bands (`methods=("band_search",)`,
    p-values paid for the bands searched), on the ball records: evidence of what lines
    they hold, not a candidate setting."""
    search = dataclasses.replace(settings, methods=("band_search",))
    rows = []
    for path, rec, x, fs, info in recs:
        if rec.label != "ball":
            continue
        res = jb.diagnose(x, fs, rec.shaft_hz, jb.get_bearing(rec.bearing), search)
        rows.append({"record": path.name, "true": rec.label, "band_search": res.fault,
                     "significant": res.significant,
                     "bands_hz": {f: res.evidence[f]["band_hz"] for f in res.p_values}}
                    | {f"p_{k}": v for k, v in res.p_values.items()})
    return rows


def sensor_sections(recs, settings):
    """`(markdown lines, results)` of the other sensors and the band-search evidence."""
    t0 = time.perf_counter()
    table, sensor_rows = other_sensors(recs, settings)
    evidence = band_search_evidence(recs, settings)
    md = ["", "## Other sensors (default setting, never used to choose anything)", "",
          "Every record's fan-end (FE) and base-plate (BA) channels (the normal record: "
          "FE only), the drive-end bearing's geometry.", "", "| channel | right |", "|---|---|"]
    md += [f"| {c} | {_tally_text(t)} |" for c, t in table.items()]
    md += ["", "## Where the ball records' lines are (band search: every band of the tree, "
           "p-values times the number of bands)", "",
           "| record | band search names | significant (alpha/3) | p outer / inner / ball | "
           "ball's band (Hz) |", "|---|---|---|---|---|"]
    md += [f"| {r['record']} | {r['band_search']} | {', '.join(r['significant']) or '-'} | "
           f"{r['p_outer_race']:.2g} / {r['p_inner_race']:.2g} / {r['p_ball']:.2g} | "
           f"{r['bands_hz']['ball'][0]:.0f}-{r['bands_hz']['ball'][1]:.0f} |"
           for r in evidence]
    result = {"other_sensors": table, "other_sensor_rows": sensor_rows,
              "ball_band_search": evidence,
              "sensor_sections_wall_time_s": time.perf_counter() - t0}
    return md, result


def speed_without_a_guess(recs, settings, channels=("DE", "FE", "BA"), verdicts=None):
    """`(markdown lines, results)`: `jb.find_shaft_speed` (no guess, default range) on
    every record's three sensors against the shaft's speed, and the drive-end records
    diagnosed at the speed found against their verdicts at the file's rpm (`verdicts`,
    record name -> fault, where the caller has them; else diagnosed here). The shaft's
    speed is the file's rpm, or where the shaft harmonics near the nominal speed put it
    more than 1 % away (OR007@12_1), that estimate. The coarse search's settings were
    chosen on these same channels (in-sample); its default range (300-6000 rpm) was set
    before this table was first made."""
    t0 = time.perf_counter()
    rows = []
    for path, rec, _, _, info in recs:
        true_hz = rec.shaft_hz
        if abs(info["rpm_from_signal_off_percent"]) > 1.0 and info["rpm_from_signal_reliable"]:
            true_hz = info["rpm_from_signal"] / 60.0
        for channel in channels:
            try:
                other = rec if channel == rec.channel else jb.load_cwru(path, channel=channel)
            except ValueError:  # the normal record has no BA channel
                continue
            x, fs = _signal_12k(other)
            try:
                est = jb.find_shaft_speed(x, fs)
            except ValueError as err:  # the normal record: 5.1 s, under the 8 s needed
                rows.append(dict(info) | {"channel": channel, "refused": str(err)})
                continue
            ratio = est.shaft_hz / true_hz
            row = dict(info) | {"channel": channel, "found_rpm": est.shaft_hz * 60.0,
                                "ratio_to_shaft": ratio, "reliable": est.reliable,
                                "submultiple": est.submultiple,
                                "right": abs(ratio - 1) < 0.005}
            if channel == "DE":
                try:
                    at_found = jb.diagnose(x, fs, est.shaft_hz, jb.get_bearing(rec.bearing),
                                           settings).fault
                except ValueError:  # e.g. lines too near 0 Hz at a fifth of the speed
                    at_found = "refused"
                at_file = (verdicts[path.name] if verdicts else
                           jb.diagnose(x, fs, rec.shaft_hz, jb.get_bearing(rec.bearing),
                                       settings).fault)
                row |= {"verdict_at_found_speed": at_found, "verdict_at_file_rpm": at_file}
            rows.append(row)
    refused = [f"{r['record']} {r['channel']}" for r in rows if "refused" in r]
    rows = [r for r in rows if "refused" not in r]
    groups = {}
    for r in rows:
        size = "normal" if r["true"] == "normal" else f'{r["size_in"]:.3f}"'
        groups.setdefault((size, r["channel"]), []).append(r)
    md = ["", "## Shaft speed without a guess (`jb.find_shaft_speed`, 300-6000 rpm)", "",
          "Within 0.5 % of the shaft's speed, per fault size and sensor (settings chosen on "
          "these channels: in-sample), and how many wrong ones it called reliable:", "",
          "| group | sensor | right | wrong, reliable |", "|---|---|---|---|"]
    md += [f"| {g} | {c} | {sum(r['right'] for r in v)} / {len(v)} | "
           f"{sum((not r['right']) and r['reliable'] for r in v)} |"
           for (g, c), v in sorted(groups.items())]
    wrong = [f"{r['record']} {r['channel']} x{r['ratio_to_shaft']:.3f}" for r in rows
             if not r["right"]]
    de = [r for r in rows if r["channel"] == "DE"]
    same = [r for r in de if r["verdict_at_found_speed"] == r["verdict_at_file_rpm"]]
    md += ["", f"Wrong: {', '.join(wrong) or 'none'}. Refused (shorter than the 8 s "
           f"needed): {', '.join(refused) or 'none'}.", "",
           f"Drive-end records diagnosed at the speed found: {len(same)} of {len(de)} "
           "verdicts equal those at the file's rpm"
           + (": changed " + ", ".join(f"{r['record']} ({r['verdict_at_file_rpm']} -> "
                                        f"{r['verdict_at_found_speed']})"
                                        for r in de if r not in same) if len(same) < len(de)
              else "") + "."]
    result = {"speed_without_a_guess": rows, "speed_without_a_guess_refused": refused,
              "speed_without_a_guess_wall_time_s": time.perf_counter() - t0}
    return md, result


def main(*, data=pathlib.Path("../shared/data"), out=pathlib.Path("out/cwru_diagnosis"),
         seed: int = 0, sim_duration: float = 1.0, plot: bool = True,
         quick: bool | None = None, sections: str = "all") -> dict:
    jax.config.update("jax_enable_x64", True)
    global SMOKE_TEST
    if quick is not None:
        SMOKE_TEST = quick
    if SMOKE_TEST:
        sim_duration = 0.5  # the shortest record `diagnose` accepts is 0.4 s
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    recs = load_all(data)
    if sections == "sensors":  # only the other sensors and the band-search evidence
        md, result = sensor_sections(recs, jb.DiagnosisSettings())
        write_text(out / "sensors.md", "\n".join(md) + "\n")
        write_text(out / "sensors.json", json.dumps(result, indent=2))
        return result
    if sections == "speed":  # only the shaft speed without a guess
        md, result = speed_without_a_guess(recs, jb.DiagnosisSettings())
        write_text(out / "speed.md", "\n".join(md) + "\n")
        write_text(out / "speed.json", json.dumps(result, indent=2))
        return result
    if sections != "all":
        raise ValueError(f"sections must be 'all', 'sensors' or 'speed', got {sections!r}")
    candidates = dict(list(CANDIDATES.items())[:1]) if SMOKE_TEST else CANDIDATES
    default = next(iter(candidates))
    print("held-out groups", flush=True)
    by_candidate, splits, groups, results = held_out(recs, candidates)
    rows = by_candidate[default]
    with atomic_path(out / "diagnosis.csv") as tmp, tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    summary = {}
    for label in LABELS:
        sel = [r for r in rows if r["true"] == label]
        if sel:
            summary[label] = {"records": len(sel), "correct": sum(r["correct"] for r in sel),
                              "predicted": {p: sum(r["predicted"] == p for r in sel)
                                            for p in LABELS}}
    print("speed robustness", flush=True)
    factors = (0.98, 1.02) if SMOKE_TEST else (0.98, 0.99, 1.01, 1.02)
    changed = speed_robustness(recs, candidates[default], rows, factors)
    print("false alarms", flush=True)
    sizes = (dict(noise=5, noise_n=24_000, healthy=1, surrogates=1) if SMOKE_TEST else
             dict(noise=200, noise_n=24_000, healthy=10, surrogates=5))
    key_alarm, key_ramp, key_sim = jax.random.split(jax.random.key(seed), 3)
    alarms = false_alarms(recs, candidates[default], out, key_alarm, sizes)
    ies = "3 harmonics, IES"
    alarms_ies = (false_alarms(recs, candidates[ies], out, key_alarm,
                               sizes | {"surrogates": min(2, sizes["surrogates"])})
                  if ies in candidates else {})
    print("run-ups", flush=True)
    # quick: one fault kind (each kind is its own compiled simulation, ~20 s)
    ramp_rows, ramp_signals, ramp_fs = (run_ups(out, key_ramp, 1.0, ("outer_race",))
                                        if SMOKE_TEST else run_ups(out, key_ramp, 2.0))

    def fmt(v, spec):
        return "-" if v is None else format(v, spec)

    md = ["## Every record, default setting", "",
          "| record | rpm | true | predicted | band (Hz) | speed factor | p outer / inner / "
          "ball |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = "" if r["correct"] else " (wrong)"
        md.append(
            f"| {r['record']} | {r['rpm']:g} | {r['true']} | {r['predicted']}{mark} | "
            f"{r['band_lo_hz']:.0f}-{r['band_hi_hz']:.0f} | {fmt(r['speed_scale'], '.4f')} | "
            f"{r['p_outer_race']:.2g} / {r['p_inner_race']:.2g} / {r['p_ball']:.2g} |")
    md += ["", "## Held-out groups", "",
           "Per split, the candidate best on the fit group (race faults and normal first, "
           "then ball), scored on the test group. The @3:00 and @12:00 records never "
           "enter a fit. The candidates " + ", ".join(POST_HOC) + " were added after their "
           "totals over all records were seen (not blind); the last column is the choice "
           "among the first six alone. Ties on the fit group go to the first candidate "
           "listed (the default); the candidates tied with the chosen one are named. The "
           "default was designed on these same records in earlier sessions, so its test "
           "groups are in-sample for that design; the protocol shows that no candidate "
           "does better on a fit group, not that the default was chosen blind.", "",
           "| split | chosen on the fit group | fit group | test group | first six: chosen, "
           "test group |", "|---|---|---|---|---|"]
    for sp in splits:
        md.append(f"| {sp['split']} | {sp['chosen']} | {_tally_text(sp['fit'])} | "
                  f"{_tally_text(sp['test'])} | {sp['chosen_among_the_first_six']}: "
                  f"{_tally_text(sp['test_of_the_first_six_choice'])} |")
    md += ["", "Fit-group scores (race faults and normal right, ball right) of every "
           "candidate, per split:", "",
           "| candidate | " + " | ".join(sp["split"] for sp in splits) + " |",
           "|---|" + "---|" * len(splits)]
    for name in splits[0]["fit_scores"] if splits else ():
        md.append(f"| {name} | " + " | ".join(
            "{} + {}".format(*sp["fit_scores"][name]) for sp in splits) + " |")
    md += ["", "Default setting, by group:", "", "| group | right |", "|---|---|"]
    md += [f"| {g} | {_tally_text(t)} |" for g, t in groups.items()]
    md += ["", "## Speed robustness (default setting)", "",
           "| rpm factor | verdicts changed |", "|---|---|"]
    md += [f"| {f} | {len(c)} of {len(rows)}{': ' + ', '.join(c) if c else ''} |"
           for f, c in changed.items()]
    off = [r["rpm_from_signal_off_percent"] for r in rows]
    far = [f"{r['record']} {r['rpm_from_signal_off_percent']:+.2f} %" for r in rows
           if abs(r["rpm_from_signal_off_percent"]) > 0.2]
    md += ["", "## Shaft speed from the signal", "",
           "`jb.estimate_shaft_speed` near the nominal speed of each record's load (CWRU's "
           "table: 1797, 1772, 1750, 1730 rpm), against the file's rpm: "
           f"{sum(abs(v) <= 0.2 for v in off)} of {len(off)} within 0.2 % (median |off| "
           f"{np.median(np.abs(off)):.3f} %), "
           f"{sum(r['rpm_from_signal_reliable'] for r in rows)} reliable"
           + (f"; further off: {', '.join(far)}" if far else "") + "."]
    md += ["", "## False alarms (record-level: min p < alpha/3)", "",
           "| signals | n | alpha 0.01 | alpha 0.05 | alpha 0.1 |", "|---|---|---|---|---|"]
    md += [f"| {k} | {v['n']} | {v['0.01']:.3f} | {v['0.05']:.3f} | {v['0.1']:.3f} |"
           for k, v in alarms.items()]
    if alarms_ies:
        md += ["", "False alarms of the IES method alone:", "",
               "| signals | n | alpha 0.01 | alpha 0.05 | alpha 0.1 |", "|---|---|---|---|---|"]
        md += [f"| {k} | {v['n']} | {v['0.01']:.3f} | {v['0.05']:.3f} | {v['0.1']:.3f} |"
               for k, v in alarms_ies.items()]
    md += ["", "## Run-ups 20 -> 40 Hz (simulated, noise at 1/4 RMS)", "",
           "| fault | order domain | p | line (order) | theory (order) | time domain at the "
           "mean speed | p |", "|---|---|---|---|---|---|---|"]
    md += [f"| {r['fault']} | {r['order_domain']} | {r['order_p']:.2g} | "
           f"{r['order_line']:.4f} | {r['theory_order']:.4f} | {r['time_domain']} | "
           f"{r['time_p']:.2g} |" for r in ramp_rows]

    # Simulated against measured, side by side.
    comparisons = {}
    keys = jax.random.split(key_sim, len(COMPARE))
    chosen = [(p, rec, jb.get_bearing(rec.bearing), res) for p, rec, _, _, res in results
              if p.name in COMPARE]
    for (path, rec, geometry, res), key in zip(chosen, keys):
        sim = simulate_like(rec, res.band_hz, sim_duration, key)
        sim_res = jb.diagnose(sim.acceleration, rec.fs, rec.shaft_hz, geometry)
        fam = rec.label
        comparisons[path.name] = {
            "measured": {"fault": res.fault, "line_hz": res.evidence[fam]["first_line_hz"],
                         "band_hz": res.band_hz},
            "simulated": {"fault": sim_res.fault,
                          "line_hz": sim_res.evidence[fam]["first_line_hz"],
                          "band_hz": sim_res.band_hz},
            "theoretical_hz": res.evidence[fam]["theoretical_hz"],
            "simulated_accuracy_percent": float(jb.frequency_accuracy(
                sim_res.evidence[fam]["first_line_hz"], res.evidence[fam]["theoretical_hz"])),
            "measured_accuracy_percent": float(jb.frequency_accuracy(
                res.evidence[fam]["first_line_hz"], res.evidence[fam]["theoretical_hz"])),
        }
        comparisons[path.name]["_signals"] = (rec, res, sim, sim_res, geometry)
    md.append("\nSimulated against measured (model resonance at the measured band centre):\n")
    md.append("| record | theory (Hz) | measured line (Hz) | accuracy (%) | simulated line "
              "(Hz) | accuracy (%) | simulated diagnosis |")
    md.append("|---|---|---|---|---|---|---|")
    for name, c in comparisons.items():
        md.append(f"| {name} | {c['theoretical_hz']:.2f} | {c['measured']['line_hz']:.2f} | "
                  f"{c['measured_accuracy_percent']:.2f} | {c['simulated']['line_hz']:.2f} | "
                  f"{c['simulated_accuracy_percent']:.2f} | {c['simulated']['fault']} |")
    # Where the ball comb fits on the outer-race records, against the outer race's speed.
    ratios = [res.evidence["ball"]["speed_scale"] / res.evidence["outer_race"]["speed_scale"]
              for _, rec, _, _, res in results if rec.label == "outer_race"]
    g = jb.get_bearing("cwru-6205-de")
    near = {"12 FTF": 12 * g.cage_order, "BPFO + fr": g.bpfo_order + 1}
    md += ["", "## The ball comb on the outer-race records", "",
           f"Its fitted speed over the outer race's, on {len(ratios)} records: "
           + ", ".join(f"{v:.4f}" for v in sorted(ratios)) + ". On the 6205, "
           + ", ".join(f"{k} = {float(v / (2 * g.bsf_order)):.4f} x 2 BSF"
                       for k, v in near.items())
           + ": inside the ball family's +-3 % search, so on an outer-race record the "
           "ball family's significance can be the race fault's own sidebands."]
    print("other sensors, band search", flush=True)
    sensor_md, sensor_result = sensor_sections(recs, candidates[default])
    md += sensor_md
    print("shaft speed without a guess", flush=True)
    speed_md, speed_result = speed_without_a_guess(
        recs, candidates[default], verdicts={r["record"]: r["predicted"] for r in rows})
    md += speed_md
    write_text(out / "diagnosis.md", "\n".join(md) + "\n")

    if plot:
        n = len(results)
        cols = 5
        nrows = int(np.ceil(n / cols))
        fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 2.8 * nrows),
                                 constrained_layout=True, squeeze=False)
        for ax, (path, rec, x, fs, res) in zip(axes.ravel(), results):
            draw_ses_panel(ax, x, fs, jb.get_bearing(rec.bearing), res,
                           title=f"{path.stem.replace('12k_Drive_End_', '')}: "
                                 f"{rec.label} -> {res.fault}")
            ax.legend().set_visible(False)
            ax.set_yticks([])
        for ax in axes.ravel()[n:]:
            ax.axis("off")
        fig.suptitle("CWRU drive end: squared envelope spectra of the pre-whitened records in "
                     "the kurtogram band, power over median (dB); red BPFO, blue BPFI, green "
                     "2xBSF at the fitted speed factor (bold: named family)")
        save_figure(fig, out / "envelope_grid.png", dpi=80)
        plt.close(fig)
        fig, axes = plt.subplots(len(comparisons), 2, figsize=(13, 3.4 * len(comparisons)),
                                 constrained_layout=True, squeeze=False)
        for row, (name, c) in zip(axes, comparisons.items()):
            rec, res, sim, sim_res, geometry = c["_signals"]
            span = int(0.1 * rec.fs)
            t = np.arange(span) / rec.fs
            meas = rec.signal[:span] / np.max(np.abs(rec.signal[:span]))
            simu = np.asarray(sim.acceleration_g[:span])
            simu = simu / np.max(np.abs(simu))
            row[0].plot(t, meas, lw=0.5, color="k", label="measured")
            row[0].plot(t, simu - 2.2, lw=0.5, color="tab:red", label="simulated (offset)")
            row[0].set_title(f"{name}: waveforms, each normalised", fontsize=9)
            row[0].set_xlabel("time (s)")
            row[0].legend(fontsize=7, loc="upper right")
            for x, r, color, lab in ((rec.signal, res, "k", "measured"),
                                     (np.asarray(sim.acceleration), sim_res, "tab:red",
                                      "simulated")):
                f, a = jb.squared_envelope_spectrum(x, rec.fs, r.band_hz)
                a = np.asarray(a)
                keep = (f > 2) & (f < 550)
                row[1].plot(f[keep], a[keep] / a[keep].max(), lw=0.6, color=color, label=lab,
                            alpha=0.8)
            f0 = c["theoretical_hz"]
            for h in (1, 2, 3):
                row[1].axvline(h * f0, color="tab:blue", ls="--", lw=0.7)
            row[1].set_title(f"squared envelope spectra (normalised); dashed: 1-3 x "
                             f"{f0:.2f} Hz", fontsize=9)
            row[1].set_xlabel("frequency (Hz)")
            row[1].legend(fontsize=7)
        save_figure(fig, out / "simulated_vs_measured.png", dpi=90)
        plt.close(fig)
        fig, axes = plt.subplots(1, len(ramp_signals), figsize=(5.2 * len(ramp_signals), 3.4),
                                 constrained_layout=True, squeeze=False)
        geometry = jb.get_bearing("cwru-6205-de")
        for ax, (label, (a, angle, res)) in zip(axes[0], ramp_signals.items()):
            _draw_order_panel(ax, a, ramp_fs, angle, geometry, res, label)
        save_figure(fig, out / "runup_order_spectra.png", dpi=90)
        plt.close(fig)
    for c in comparisons.values():
        c.pop("_signals")
    settings = candidates[default]
    result = {"rows": rows, "summary": summary, "comparisons": comparisons,
              "held_out": splits, "groups": groups,
              "speed_robustness": {str(k): v for k, v in changed.items()},
              "false_alarms": alarms, "false_alarms_ies": alarms_ies, "run_ups": ramp_rows,
              **sensor_result, **speed_result,
              "wall_time_s": time.perf_counter() - t_start,
              "settings": {f.name: getattr(settings, f.name)
                           for f in dataclasses.fields(settings)},
              "version": jb.__version__}
    write_text(out / "diagnosis.json", json.dumps(result, indent=2))
    return result


def _draw_order_panel(ax, a, fs, angle, geometry, res, label):
    """The order spectrum of the squared envelope that `diagnose_order_domain` tested."""
    x = np.asarray(jb.prewhiten(a - a.mean()))
    env2 = np.abs(np.asarray(jb.analytic_signal(x, fs, res.band_hz))) ** 2
    spr = 128
    _, e = jb.angular_resample(env2, angle, spr)
    orders, amp = jb.order_spectrum(e, spr)
    power = np.asarray(amp) ** 2
    keep = (orders > 0.5) & (orders < 18)
    ax.plot(orders[keep], 10 * np.log10(power[keep] / np.median(power[keep])), lw=0.6,
            color="k")
    theory = {"outer_race": float(geometry.bpfo_order), "inner_race": float(geometry.bpfi_order),
              "ball": 2 * float(geometry.bsf_order)}[label]
    for h in (1, 2, 3):
        ax.axvline(h * theory, color="tab:red", ls="--", lw=0.8,
                   label="theory" if h == 1 else None)
    ax.set_xlabel("order (multiples of shaft speed)")
    ax.set_ylabel("power over median (dB)")
    ax.set_title(f"run-up 20->40 Hz, {label}: {res.fault} (p {p_text(res.p_values[label])})",
                 fontsize=9)
    ax.legend(fontsize=7)


# %%
if __name__ == "__main__":
    ap = argparse.ArgumentParser(
        description="Diagnose every CWRU record: held-out groups, speed robustness, false "
                    "alarms, simulated run-ups, simulated against measured.")
    ap.add_argument("--data", type=pathlib.Path,
                    default=pathlib.Path(os.environ.get("JAXBEARING_DATA", "../shared/data")),
                    help="data folder holding cwru/ (default $JAXBEARING_DATA or "
                         "../shared/data)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/cwru_diagnosis"),
                    help="output folder (default out/cwru_diagnosis)")
    ap.add_argument("--seed", type=int, default=0, help="PRNG seed of the simulations "
                    "(default 0)")
    ap.add_argument("--quick", action="store_true",
                    help="three records, one candidate, small calibration sets (also "
                         "SMOKE_TEST=1)")
    ap.add_argument("--no-plot", action="store_true", help="skip the figures")
    ap.add_argument("--sections", choices=("all", "sensors", "speed"), default="all",
                    help="all (default), or only the other sensors (FE, BA channels) and "
                         "the ball records' band search (OUT/sensors.md, sensors.json), or "
                         "only the shaft speed without a guess (OUT/speed.md, speed.json)")
    a = ap.parse_args()
    main(data=a.data, out=a.out, seed=a.seed, plot=not a.no_plot, sections=a.sections,
         quick=True if a.quick else None)
    print((a.out / {"all": "diagnosis.md", "sensors": "sensors.md",
                     "speed": "speed.md"}[a.sections]).read_text())
