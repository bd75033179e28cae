"""Smoke-run every experiment with tiny arguments (SMOKE_TEST=1)."""

import importlib.util
import pathlib

import numpy as np
import pytest

import jaxbearing as jb


EXPERIMENTS = pathlib.Path(__file__).resolve().parents[1] / "experiments"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_simulate_faults_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("simulate_faults")
    result = module.main(out=tmp_path, plot=True)
    assert {r["fault"] for r in result["rows"]} == {"none", "outer", "inner", "ball"}
    assert (tmp_path / "results.json").exists() and (tmp_path / "signatures.png").exists()
    assert all(r["rms_g"] > 0 for r in result["rows"])
    outer = next(r for r in result["rows"] if r["fault"] == "outer")
    # 0.05 s gives 20 Hz bins; the line still lands on BPFO within one bin.
    assert outer["largest_line_hz"] == pytest.approx(outer["theoretical_hz"], abs=20.0)


@pytest.mark.slow
def test_cwru_diagnosis_smoke(tmp_path, monkeypatch, data_dir):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("cwru_diagnosis")
    result = module.main(data=data_dir, out=tmp_path, plot=True)
    labels = {r["record"]: (r["true"], r["predicted"]) for r in result["rows"]}
    assert labels["normal_0_97.mat"] == ("normal", "normal")
    assert labels["12k_Drive_End_OR007@6_0_130.mat"] == ("outer_race", "outer_race")
    for name in ("diagnosis.csv", "diagnosis.md", "envelope_grid.png",
                 "simulated_vs_measured.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert set(result["comparisons"]) == set(module.COMPARE)
    # The speed without a guess on the two fault records' sensors, each within 0.5 % of
    # the file's rpm, and the verdicts kept; the normal record (5.1 s) is refused.
    speed = result["speed_without_a_guess"]
    assert len(speed) == 6 and all(r["right"] for r in speed)
    assert result["speed_without_a_guess_refused"] == ["normal_0_97.mat DE",
                                                       "normal_0_97.mat FE"]
    assert all(r["verdict_at_found_speed"] == r["verdict_at_file_rpm"]
               for r in speed if r["channel"] == "DE")


@pytest.mark.slow
def test_spall_size_study_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("spall_size_study")
    result = module.main(out=tmp_path, plot=True)
    assert set(result["studies"]) == {"outer_depth", "outer_width", "inner_depth",
                                      "inner_width"}
    geometry = module.jb.get_bearing("cwru-6205-de")
    rb = geometry.ball_diameter / 2
    for name, rows in result["studies"].items():
        assert all(r["ok"] for r in rows)
        assert all(np.isfinite(r["line_g2"]) and r["line_g2"] > 0 for r in rows), name
        # The curvature cap against its small-angle closed form, the sagitta difference
        # s^2 / 2 (1/rb -+ 1/R) of a chord 2 s = 2 R h (outer: concave, inner: convex).
        kind = name.split("_")[0]
        radius = module._race_radius(kind, geometry)
        sign = -1 if kind == "outer" else 1
        for r in rows:
            s = radius * r["width_rad"] / 2
            cap = s**2 / 2 * (1 / rb + sign / radius)
            # (next order: about (s / rb)^2 / 4 relative, 0.2 % at 0.03 rad)
            assert r["effective_depth_m"] == pytest.approx(min(r["depth_m"], cap), rel=5e-3)
    depth = result["studies"]["outer_depth"]
    assert any(r["depth_m"] < r["effective_depth_m"] * 1.0001 for r in depth)  # below cap
    # Above the cap (0.002 rad: 0.058 um) 0.9, 1 and 3 mm give one effective depth.
    deep = [r["effective_depth_m"] for r in depth if r["depth_m"] >= 0.9e-3]
    assert max(deep) == pytest.approx(min(deep), rel=1e-12)
    # Below the cap the line grows with the depth; at and above it, it stays.
    lines = [r["line_g2"] for r in depth]
    shallow = [r["line_g2"] for r in depth if r["depth_m"] < r["effective_depth_m"] * 1.0001]
    assert all(a < b for a, b in zip(shallow, shallow[1:])), shallow
    assert max(lines) == pytest.approx(lines[-1], rel=1e-6)
    table = {(r["bearing"], r["rpm"]): r for r in result["fault_frequencies"]}
    # CWRU's published multipliers for the 6205 drive-end bearing: BPFO 3.5848, BPFI 5.4152.
    assert table[("cwru-6205-de", 1797)]["BPFO_order"] == pytest.approx(3.5848, rel=2e-4)
    assert table[("cwru-6205-de", 1797)]["BPFI_order"] == pytest.approx(5.4152, rel=2e-4)
    assert (tmp_path / "results.md").stat().st_size > 0
    assert (tmp_path / "spall_size.png").stat().st_size > 0


def _run_notebook(name, monkeypatch):
    import json

    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.setenv("SMOKE_TEST", "1")
    path = EXPERIMENTS.parent / "notebooks" / name
    namespace: dict = {}
    for cell in json.loads(path.read_text())["cells"]:
        if cell["cell_type"] == "code":
            exec(compile("".join(cell["source"]), path.name, "exec"), namespace)
    import matplotlib.pyplot as plt

    plt.close("all")
    return namespace


def test_every_notebook_has_a_test():
    names = {p.name for p in (EXPERIMENTS.parent / "notebooks").glob("*.ipynb")}
    assert names == {"01_dynamics_tour.ipynb", "02_diagnosis_cwru.ipynb",
                     "03_identification.ipynb", "04_prognosis_rul.ipynb"}


@pytest.mark.slow
def test_dynamics_notebook_executes(monkeypatch):
    ns = _run_notebook("01_dynamics_tour.ipynb", monkeypatch)
    assert float(ns["bearing"].bpfo(1797 / 60)) == pytest.approx(107.36, abs=0.01)


def test_diagnosis_notebook_names_the_shipped_records(monkeypatch):
    # Real records shipped in the package: no data set needed. The ball excerpt (B021) is
    # not asserted: ball faults are the weak family (README, diagnosis status).
    ns = _run_notebook("02_diagnosis_cwru.ipynb", monkeypatch)
    called = {name: row["called"] for name, row in ns["rows"].items()}
    assert called["inner"] == "inner_race"
    assert called["outer"] == "outer_race"
    assert called["normal"] == "normal"
    assert ns["sim_res"].fault == "outer_race"  # the simulated spall, same analysis


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::jaxbearing.ImplausibleInputWarning")
@pytest.mark.filterwarnings("ignore:not at a minimum:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:.*free parameters ended at the search bounds:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:the identified noise:RuntimeWarning")
def test_identification_notebook_executes(monkeypatch):
    ns = _run_notebook("03_identification.ipynb", monkeypatch)
    fit = ns["fit"]
    assert fit.loss_refined <= fit.loss_swarm  # refinement keeps its best iterate
    assert set(fit.parameters) == set(ns["problem"].names)
    # A smoke check (the template's outer-race fault puts the line there; a fit at smoke
    # size shows little more): the identified model simulates without failure and keeps
    # the record's signature, its strongest squared-envelope line below 500 Hz on
    # BPFO, within one 10 Hz bin (0.1 s of signal), in the band diagnosis chose (the
    # nearest other candidates: 2 x BPFO 214 Hz, BPFI 162 Hz, the shaft's 30 Hz).
    sim, rec, found = ns["sim"], ns["rec"], ns["found"]
    assert bool(sim.ok)
    bpfo = float(ns["bearing"].bpfo(rec.shaft_hz))
    f, a = ns["jb"].squared_envelope_spectrum(np.asarray(sim.acceleration_g), rec.fs,
                                              found.band_hz)
    peak_hz, _ = ns["jb"].peak_in_band(f, a, 50.0, 500.0)
    assert abs(float(peak_hz) - bpfo) <= 10.0


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:NUTS diagnostics:RuntimeWarning")
def test_prognosis_notebook_executes(monkeypatch):
    ns = _run_notebook("04_prognosis_rul.ipynb", monkeypatch)
    assert 1100 < ns["jb"].percentiles(ns["rul"])["50"] < 1700  # truth 1545
    lo, hi = np.percentile(ns["unit"].rul, [5, 95])
    assert lo <= 600.0 <= hi


@pytest.mark.slow
# The smoke-size fit can put the resonance above the 12 kHz records' Nyquist frequency;
# simulate then warns (ImplausibleInputWarning), rightly, and the run goes on.
@pytest.mark.filterwarnings("ignore::jaxbearing.ImplausibleInputWarning")
# Smoke sizes (4 particles, one iteration) give poor fits, which identify says.
@pytest.mark.filterwarnings("ignore:not at a minimum:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:.*free parameters ended at the search bounds:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:the identified noise:RuntimeWarning")
def test_identify_cwru_smoke(tmp_path, monkeypatch, data_dir):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("identify_cwru")
    result = module.main(data=data_dir, out=tmp_path, plot=True)
    (case,) = result["recovery"]
    assert set(case["identified"]) == {"kr", "cr", "kb", "c", "depth", "noise"}
    assert set(case["uncertainty"]["standard_error"]) == set(case["identified"])
    assert 3.0 < result["snr"] < 5.0  # the CWRU records' median (measured 4.01)
    loads = result["cwru"]["outer_race"]["loads"]
    assert set(loads) == {"0", "1"} and loads["0"]["in_sample"] and not loads["1"]["in_sample"]
    assert len(loads["1"]["lines_db"]) == 3
    for name in ("identification.png", "results.md", "results.json"):
        assert (tmp_path / name).exists()
    # A rerun reads the finished cases instead of recomputing them.
    cached = tmp_path / "cases" / "cwru_outer_race.json"
    stamp = cached.stat().st_mtime_ns
    again = module.main(data=data_dir, out=tmp_path, plot=False)
    assert cached.stat().st_mtime_ns == stamp
    assert again["cwru"]["outer_race"]["resonance_hz"] == \
        result["cwru"]["outer_race"]["resonance_hz"]


@pytest.mark.slow
def test_paris_rul_smoke(tmp_path, monkeypatch, data_dir):
    monkeypatch.setenv("SMOKE_TEST", "1")
    import warnings

    module = _load("paris_rul")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # tiny chains: poor diagnostics
        result = module.main(data=data_dir, out=tmp_path, plot=True)
    assert set(result["nuts"]["rul_percentiles"]) == {"5", "50", "95"}
    assert result["sequential"][-1]["cycle"] == 1500.0
    assert (tmp_path / "paris_rul.png").exists()


@pytest.mark.slow
def test_degradation_hi_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("SMOKE_TEST", "1")
    import warnings

    module = _load("degradation_hi")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # tiny chains: poor diagnostics
        result = module.main(out=tmp_path, plot=True)
    assert result["all_ok"]
    assert {r["indicator"] for r in result["ranking"]} == {
        "rms", "kurtosis", "skewness", "crest_factor", "peak_to_peak"}
    assert all("prognosability" in r for r in result["ranking"])
    row = result["synthetic"]["sequential"][0]
    assert set(row["physics_linked"]["rul_percentiles"]) == {"5", "50", "95"}
    for name in ("degradation_hi.json", "degradation_hi.md", "health_indicators.png",
                 "physics_linked_rul.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_femto_rul_physics_key_stream_shares_no_key_with_the_main_stream():
    import jax

    module = _load("femto_rul")
    main, physics = (list(s) for s in module.key_streams(0))

    def data(k):
        return tuple(np.asarray(jax.random.key_data(k)).ravel().tolist())

    # The main stream is the one every run before paris-physics drew from.
    assert [data(k) for k in main] == [data(k) for k in
                                       jax.random.split(jax.random.key(0), 512)]
    # Neither a main key nor the halves `prior_for` splits it into is a physics key.
    reached = {data(k) for k in main} | {data(c) for k in main for c in jax.random.split(k)}
    assert not reached & {data(k) for k in physics}


def test_femto_rul_shapes_without_a_map_share_one_batch_and_maps_get_their_own(monkeypatch):
    import types

    import jax

    import jaxbearing as jb

    module = _load("femto_rul")
    calls = []

    onset_cells = []

    def fake_batch(ts, hs, *, prior, key, propagation, nows, **kw):
        calls.append((len(ts), propagation, np.asarray(jax.random.key_data(key)).tolist()))
        onset_cells.append(kw["onset_cells"])
        return [types.SimpleNamespace(rul=np.array([1.0, 2.0]), now=n, divergences=0,
                                      samples={"onset": np.array([0.0, 1.0])},
                                      chain_log_density=[0.0], warnings=[]) for n in nows]

    monkeypatch.setattr(jb, "run_two_stage_batch", fake_batch)
    t = np.arange(1.0, 41.0) * 10.0
    cols = {"t_elapsed_nominal_s": t, "h_rms_g": np.linspace(1.0, 2.0, t.size)}
    cfg = {"draws": 10, "chains": 1, "onset_cells": 64}
    key = jax.random.key(3)
    # Six populations' equal exponential shapes (distinct objects): one batch, the key.
    cases = [{"cols": cols, "prior": None, "propagation": jb.Propagation()} for _ in range(6)]
    assert len(module.predict(cases, key, cfg)) == 6
    assert len(calls) == 1 and calls[0][0] == 6
    assert calls[0][2] == np.asarray(jax.random.key_data(key)).tolist()
    assert onset_cells == [64]  # the onset move as configured
    # Two maps: a batch each, in the cases' order, keys split from the one given.
    calls.clear()
    x = np.linspace(0.0, 3e-3, 7)
    shapes = [jb.Propagation("paris", observe=jb.MonotoneInterpolant.fit(x, 1.0 + c * x**1.5),
                             a0=1e-5, af=3e-3) for c in (500.0, 900.0)]
    cases = [{"cols": cols, "prior": None, "propagation": shapes[i]} for i in (0, 1, 0)]
    rows = module.predict(cases, key, cfg)
    assert [n for n, _, _ in calls] == [2, 1] and [p for _, p, _ in calls] == shapes
    assert calls[0][2] != calls[1][2] and len(rows) == 3


@pytest.mark.slow
def test_femto_rul_smoke(tmp_path, monkeypatch, data_dir):
    import json

    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("femto_rul")
    out = tmp_path / "results.json"
    features = data_dir / "run_to_failure/femto_pronostia/features/femto_snapshot_features.csv"
    result = module.main(features=features, out=out, plot=True, previous=False)
    written = json.loads(out.read_text())
    assert set(written) == {"Bearing1_4", "Bearing3_3"}
    for r in written.values():
        assert set(r) == {"rul_s", "rul_5_s", "rul_95_s"}
        # The Bayes action of the asymmetric score may lie below the 5th percentile.
        assert 0 <= r["rul_5_s"] <= r["rul_95_s"] and 0 <= r["rul_s"] <= r["rul_95_s"]
    assert 0 <= result["score"] <= 1
    assert {"RUL = 0", "mean learning life - elapsed", "one-stage exponential"} <= set(
        result["methods"])
    assert result["methods"]["RUL = 0"]["score"] == 0.5**5  # any early miss: 100 % error
    # The protocol chooses the indicator (the RMS, or the spectral table's best-ranked
    # rising column on the learning bearings), the shape and the truncation model
    # together.
    columns = result["indicator_candidates"]
    assert columns[0] == "h_rms_g" and len(columns) == 2
    assert columns[1] in module.SPECTRAL and columns[1] == max(
        (r for r in result["spectral_ranking"]
         if r["indicator"] in module.SPECTRAL and r["trendability"] > 0),
        key=lambda r: r["score"])["indicator"]
    assert set(result["protocol"]) == {
        "exponential, censored", "exponential, cut", f"exponential, censored on {columns[1]}",
        f"exponential, cut on {columns[1]}"}
    chosen = next(p for p in result["protocol"].values()
                  if (p["indicator"], p["propagation"], p["truncation"]) == (
                      result["chosen_indicator"], result["chosen_propagation"],
                      result["chosen_truncation"]))
    assert chosen["score"] == max(p["score"] for p in result["protocol"].values())
    cases = chosen["cases"]
    assert all(c["actual_rul_s"] > 0 and c["bearing"] == "Bearing3_1" for c in cases)
    # the median's score, beside the Bayes action's, from the same cases
    assert chosen["score_median"] == jb.phm2012_score(
        [c["actual_rul_s"] for c in cases], [c["rul_median_s"] for c in cases])["score"]
    # What the data show at truncation: the RUL's and the ranked indicators' last block
    # over their healthy maximum, for each test bearing (Bearing1_4's RMS has risen 6x).
    assert set(result["at_truncation"]) == {"Bearing1_4", "Bearing3_3"}
    assert result["at_truncation"]["Bearing1_4"]["h_rms_g"] > 2
    assert (tmp_path / "summary.md").exists() and (tmp_path / "Bearing1_4.png").exists()


@pytest.mark.slow
@pytest.mark.parametrize("onset_cells", [None, 64])  # 64: through the batch's onset move
def test_ims_rul_smoke(tmp_path, monkeypatch, data_dir, onset_cells):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("ims_rul")
    result = module.main(ims=data_dir / "run_to_failure/ims_nasa_test2_features",
                         features=data_dir / "run_to_failure/femto_pronostia/features/"
                         "femto_snapshot_features.csv", out=tmp_path, plot=True,
                         onset_cells=onset_cells)
    assert result["settings"]["onset_cells"] == onset_cells
    rows = result["rows"]
    assert [r["fraction"] for r in rows] == [0.8, 0.95]
    for r in rows:  # the actual RUL is the time left to the end of the test
        assert r["actual_rul_h"] == pytest.approx(result["end_of_test_h"] - r["now_h"])
        assert 0 <= r["rul_5_h"] <= r["rul_95_h"]
    assert (tmp_path / "ims_rul.png").stat().st_size > 0


@pytest.mark.slow
def test_smoothing_sweep_smoke(tmp_path):
    module = _load("smoothing_sweep")
    result = module.main(out=tmp_path, quick=True, tune=(1.0,))
    assert (tmp_path / "results.json").exists()
    assert result["chosen_sharpness"] == 1.0  # the library default meets the rule
    assert len(result["report"]) == len(module.REPORT)
    # Quick records hold two impacts each, so kurtosis is noisy (measured worst 5.4 %, the
    # full run 2.2 %); RMS stays within the goal even here.
    assert result["report_worst"]["rms"] < module.GOAL["rms"]
    assert result["report_worst"]["kurtosis"] < 2 * module.GOAL["kurtosis"]


@pytest.mark.slow
def test_rul_coverage_smoke(tmp_path, monkeypatch):
    monkeypatch.setenv("SMOKE_TEST", "1")
    module = _load("rul_coverage")
    result = module.main(out=tmp_path)["designs"]["independent"]
    assert result["histories"] == 6
    for row in result["rows"]:
        assert 0.0 <= row["pit"] <= 1.0 and row["true_rul"] > 0
    # Two computations of the 90 % interval's coverage agree: the calibration curve's
    # (from each draw set's PIT) and the table's (from the 5 % and 95 % quantiles); they
    # may differ only where a truth sits within one draw of a quantile.
    curve = {round(c["level"], 2): c["empirical"] for c in result["calibration"]}
    inside = [0.05 - 1e-3 <= r["pit"] <= 0.95 + 1e-3 for r in result["rows"]]
    assert curve[0.9] == pytest.approx(np.mean(inside), abs=1e-12)
    assert result["interval_5_95"]["coverage"] == pytest.approx(curve[0.9], abs=1 / 6 + 1e-9)
    assert (tmp_path / "calibration.png").stat().st_size > 0


@pytest.mark.parametrize("name, data_arg", [("femto_rul", "features"), ("ims_rul", "ims"),
                                            ("rul_coverage", None)])
@pytest.mark.parametrize("bad, phrase", [({"target_accept": 1.5}, "target_accept must lie"),
                                         ({"draws": 0}, "num_samples must be"),
                                         ({"chains": 0}, "num_chains must be")])
def test_rul_experiments_refuse_bad_nuts_settings_before_the_data(tmp_path, name, data_arg,
                                                                  bad, phrase):
    # The data path does not exist: a check made after the load would raise
    # FileNotFoundError instead; rul_coverage has no data but would simulate first.
    paths = {data_arg: tmp_path / "missing.csv"} if data_arg else {}
    with pytest.raises(ValueError, match=phrase):
        _load(name).main(out=tmp_path / "out.json" if name == "femto_rul" else tmp_path,
                         **paths, **bad)


@pytest.mark.parametrize("name, data_arg", [("femto_rul", "features"), ("ims_rul", "ims"),
                                            ("rul_coverage", None)])
def test_rul_experiments_refuse_bad_onset_cells_before_any_folder(tmp_path, name, data_arg):
    out = tmp_path / "new"
    paths = {data_arg: tmp_path / "missing.csv"} if data_arg else {}
    with pytest.raises(ValueError, match="onset_cells must be an integer >= 8 or None"):
        _load(name).main(out=out / "out.json" if name == "femto_rul" else out,
                         **paths, onset_cells=4)
    assert not out.exists()
