"""Health-indicator criteria against hand-computed values and their definitions."""

import numpy as np
import pytest

import jaxbearing as jb


def test_monotonicity_counts_signs_of_differences():
    assert jb.monotonicity([1.0, 2.0, 3.0, 4.0]) == 1.0
    assert jb.monotonicity([4.0, 3.0, 2.0, 1.0]) == 1.0
    assert jb.monotonicity([1.0, 2.0, 1.0, 2.0, 1.0]) == 0.0
    # +, -, +: |2 - 1| / 3; a flat step counts neither way.
    assert jb.monotonicity([1.0, 2.0, 1.0, 3.0]) == pytest.approx(1 / 3, abs=1e-15)
    assert jb.monotonicity([1.0, 1.0, 2.0, 3.0]) == pytest.approx(2 / 3, abs=1e-15)


def test_moving_average_shrinks_symmetrically_and_keeps_lines():
    x = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    # window 5: ends 1 point, next 3 points, centre 5 points.
    expect = [1.0, 7 / 3, 31 / 5, 28 / 3, 16.0]
    assert np.allclose(jb.moving_average(x, 5), expect, rtol=0, atol=1e-14)
    line = 3.0 * np.arange(20.0) - 7.0
    assert np.allclose(jb.moving_average(line, 7), line, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="odd"):
        jb.moving_average(x, 4)


def test_robustness_is_one_on_a_line_and_matches_the_formula():
    assert jb.robustness(1.0 + np.arange(10.0)) == pytest.approx(1.0, abs=1e-14)
    x = np.array([1.0, 3.0, 2.0, 5.0, 4.0, 6.0])
    trend = np.asarray(jb.moving_average(x, 3))
    expect = np.mean(np.exp(-np.abs((x - trend) / x)))
    assert float(jb.robustness(x, 3)) == pytest.approx(expect, rel=1e-14)
    assert float(jb.robustness(x, 3)) < 1.0
    with pytest.raises(ValueError, match="must not be 0"):
        jb.robustness([1.0, 0.0, 2.0])


def test_trendability_is_pearson_with_the_factors_k():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 10, 30))
    x = t**1.5 + rng.normal(0, 2.0, 30)
    assert float(jb.trendability(x, t)) == pytest.approx(np.corrcoef(x, t)[0, 1], abs=1e-12)
    assert float(jb.trendability(-t, t)) == pytest.approx(-1.0, abs=1e-14)
    # The thesis's misprint (no K in the denominator) would give a different number.
    k = x.size
    misprint = (k * np.sum(x * t) - x.sum() * t.sum()) / np.sqrt(
        (np.sum(x**2) - x.sum() ** 2) * (np.sum(t**2) - t.sum() ** 2) + 0j)
    assert abs(misprint - float(jb.trendability(x, t))) > 0.1


def test_prognosability_from_trend_ends():
    same = [np.linspace(1, 5, 20), np.linspace(1, 5, 30)]
    assert jb.prognosability(same) == pytest.approx(1.0, abs=1e-14)
    a, b = np.linspace(1, 4, 20), np.linspace(1, 6, 20)
    # Ends 4 and 6 (std 1), spans 3 and 5 (mean 4): exp(-1/4). Lines are their own trend.
    assert jb.prognosability([a, b]) == pytest.approx(np.exp(-0.25), rel=1e-12)
    with pytest.raises(ValueError, match="at least 2 units"):
        jb.prognosability([a])


def test_rank_indicators_puts_a_clean_trend_first():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 40)
    units_good = [1 + 4 * t**2 + rng.normal(0, 0.01, 40) for _ in range(3)]
    units_bad = [2 + rng.normal(0, 0.5, 40) for _ in range(3)]
    rows = jb.rank_indicators({"noise": units_bad, "trend": units_good}, t)
    assert [r["indicator"] for r in rows] == ["trend", "noise"]
    assert rows[0]["monotonicity"] > 0.8 and rows[1]["monotonicity"] < 0.5
    assert "prognosability" in rows[0]
    single = jb.rank_indicators({"trend": units_good[0]}, t)
    assert "prognosability" not in single[0]
    with pytest.raises(ValueError, match="layout"):
        jb.rank_indicators({"trend": units_good}, [t[:10]] * 3)


def test_block_average_and_healthy_normalisation():
    x = np.arange(1.0, 12.0)  # 11 samples: 3 blocks of 3, 2 dropped
    t = 10.0 * np.arange(11)
    tb, xb = jb.block_average(x, t, 3)
    assert np.array_equal(tb, [20.0, 50.0, 80.0]) and np.array_equal(xb, [2.0, 5.0, 8.0])
    h, level = jb.normalise_to_healthy(np.array([2.0, 4.0, 3.0, 10.0, 20.0, 30.0]), 0.5)
    assert level == 3.0 and h[-1] == 10.0
    with pytest.raises(ValueError, match="fewer than 3 blocks"):
        jb.block_average(x, t, 4)
    with pytest.raises(ValueError, match="NaN"):
        jb.monotonicity([1.0, np.nan, 2.0])


def test_ranking_table_and_shift():
    rows = jb.rank_indicators({"a": [np.arange(1.0, 9.0), np.arange(2.0, 10.0)]})
    table = jb.ranking_table(rows).splitlines()
    assert table[0].count("|") == 7 and table[2].startswith("| a | 1.000 |")
    assert np.array_equal(jb.shifted_to_one([-0.5, 0.0, 1.5]), [1.0, 1.5, 3.0])


def test_baseline_distance_is_the_rms_log_ratio_to_the_healthy_median_spectrum():
    # Five healthy snapshots scattered about a 16-band spectrum (one with a band x 100,
    # an outlier the median ignores and a mean would not), then five with every band
    # x 2 and one with a single band x 16. The baseline is the first half (5 of 11):
    # the distances are |ln 2| (all bands) and ln 16 / 4 (one band of 16, RMS over
    # bands), to the healthy scatter's size. A mean, or a baseline over more snapshots,
    # would fail.
    rng = np.random.default_rng(0)
    base = np.exp(rng.normal(size=16))
    healthy = base * np.exp(0.01 * rng.normal(size=(5, 16)))
    healthy[2, 3] *= 100.0
    one_band = base.copy()
    one_band[5] *= 16.0
    x = np.vstack([healthy, np.tile(2 * base, (5, 1)), one_band])
    d = jb.baseline_distance(x)
    assert np.all(np.delete(d[:5], 2) < 0.02)
    np.testing.assert_allclose(d[2], np.log(100.0) / 4, atol=0.01)
    np.testing.assert_allclose(d[5:10], np.log(2.0), atol=0.01)
    np.testing.assert_allclose(d[10], np.log(16.0) / 4, atol=0.01)
    # healthy_fraction moves the baseline: over the first 10 (five healthy, five
    # raised), the median sits half-way in log, ln 2 / 2 from the raised spectra, in
    # all bands but the outlier's (there the median is the raised level): sqrt(15/16)
    # ln 2 / 2.
    np.testing.assert_allclose(jb.baseline_distance(x, healthy_fraction=10 / 11)[5:10],
                               np.sqrt(15 / 16) * np.log(2.0) / 2, atol=0.01)
    for bad, phrase in ((x[:2], "snapshots >= 3"), (-x, "> 0"), (x * np.nan, "NaN")):
        with pytest.raises(ValueError, match=phrase):
            jb.baseline_distance(bad)
