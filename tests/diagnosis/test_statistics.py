"""The comb test's null distribution, p-values and speed refinement, against signals whose
truth is known: Gaussian noise (no line), and lines placed at a known speed factor."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU

import jaxbearing as jb
from jaxbearing.diagnosis import _comb


FS, N = 12_000.0, 24_000  # 2 s: 0.5 Hz bins
FR = 1797 / 60


def _ses_power(xs, band=(2000.0, 4000.0)):
    """SES power of the rows of xs, computed by NumPy and SciPy (not the library)."""
    import scipy.signal

    f = np.fft.rfftfreq(xs.shape[-1], 1 / FS)
    spec = np.fft.rfft(xs, axis=-1)
    spec[..., (f < band[0]) | (f > band[1])] = 0.0
    env = np.abs(scipy.signal.hilbert(np.fft.irfft(spec, xs.shape[-1], axis=-1))) ** 2
    env -= env.mean(axis=-1, keepdims=True)
    w = np.hanning(xs.shape[-1])
    return (np.abs(np.fft.rfft(env * w, axis=-1)) * 2 / w.sum()) ** 2


def _p_values(power, orders, settings=jb.DiagnosisSettings()):
    df = FS / N
    scales = 1 + settings.speed_search * jnp.linspace(-1, 1, settings.scale_steps)
    hw = _comb.comb_window_bins(df, FR, float(np.max(orders)), settings.speed_search,
                                settings.floor_halfwidth_hz)
    windows = jnp.asarray(_comb.null_windows(settings.null_draws, len(orders), hw, 0))
    orders = jnp.asarray(orders)
    null, *_ = _comb.null_comb_statistics(windows, df, FR, orders, scales)
    stat = jax.jit(jax.vmap(lambda p: _comb.comb_statistic(p, df, FR, orders, scales, hw)))
    t, s, *_ = stat(jnp.asarray(power))
    return np.exp(np.asarray(jax.vmap(lambda v: _comb.tail_log_p(v, null))(t))), np.asarray(s)


@pytest.mark.parametrize("family", ["outer_race", "inner_race", "ball"])
def test_p_values_of_noise_spectra_are_uniform(family):
    # 400 SES of Gaussian noise made by SciPy: the p-values the synthetic null gives them
    # must be uniform. Binomial(400, 0.1) has sd 6: the 10 % tail holds 40 +- 18 (3 sd).
    power = _ses_power(np.random.default_rng(7).normal(size=(400, N)))
    orders = np.asarray(jb.family_orders(CWRU)[family])
    p, _ = _p_values(power, orders)
    assert 22 <= np.sum(p < 0.1) <= 58
    assert 120 <= np.sum(p < 0.5) <= 280  # 200 +- 30 sd
    assert np.sum(p < 0.01) <= 12  # 4 expected; P(>12) < 1e-3


def test_the_tail_is_the_empirical_one_below_q90_and_falls_exponentially_above():
    null = jnp.asarray(np.random.default_rng(0).exponential(size=9999))
    q90 = float(np.sort(np.asarray(null))[8999])
    for t in (0.1, 1.0, 2.0):
        emp = (1 + np.sum(np.asarray(null) >= t)) / 10_000
        assert float(jnp.exp(_comb.tail_log_p(t, null))) == pytest.approx(emp, rel=1e-9)
    # Exp(1) draws: the fitted tail is exp(-t) to the estimate of beta (1 +- 3 %).
    for t in (8.0, 12.0, 20.0):
        lp = float(_comb.tail_log_p(t, null))
        assert lp == pytest.approx(-t, abs=0.05 * t)
        assert lp < float(_comb.tail_log_p(t - 1.0, null))
    assert q90 == pytest.approx(math.log(10), rel=0.05)


def test_the_comb_finds_lines_placed_at_a_known_speed_factor():
    # An impulse train at BPFO x 1.017 (the rpm 1.7 % low), exciting a 3.5 kHz ringing,
    # each impact jittered by 1 % of the period (slip; a strictly periodic train is a
    # discrete spectrum, which pre-whitening removes by design): the fitted factor is
    # 1.017 to the grid step and the record's resolution.
    rng = np.random.default_rng(3)
    t = np.arange(N) / FS
    rate = float(CWRU.bpfo_order) * FR * 1.017
    x = rng.normal(size=N) * 0.5
    for t0 in np.arange(0.0, t[-1] - 0.01, 1 / rate):
        k = max(0, int((t0 + rng.normal() * 0.01 / rate) * FS))
        tail = t[: N - k][:300]
        x[k:k + tail.size] += np.exp(-tail * 800) * np.sin(2 * np.pi * 3500 * tail)
    res = jb.diagnose(x, FS, FR, CWRU)
    assert res.fault == "outer_race"
    resolution = (FS / N) / (3 * rate)  # one bin at the third harmonic, 0.15 %
    assert res.speed_scale == pytest.approx(1.017, abs=3 * resolution)  # jitter widens


def test_the_speed_factor_is_the_centre_of_exact_lines():
    # A strictly periodic train (no pre-whitening, which would remove it as discrete):
    # its lines are exact, and the factor must sit within half a bin of the third
    # harmonic of 1.012 (argmax over a flat max-of-3 plateau would miss by 1-2 bins).
    t = np.arange(N) / FS
    rate = float(CWRU.bpfo_order) * FR * 1.012
    x = np.random.default_rng(4).normal(size=N) * 0.2
    ring = np.exp(-t[:300] * 800) * np.sin(2 * np.pi * 3500 * t[:300])
    for t0 in np.arange(0.0, t[-1] - 0.03, 1 / rate):
        k = int(round(t0 * FS))
        x[k:k + 300] += ring
    res = jb.diagnose(x, FS, FR, CWRU, jb.DiagnosisSettings(prewhiten=False))
    assert res.fault == "outer_race"
    resolution = (FS / N) / (3 * rate)
    assert res.speed_scale == pytest.approx(1.012, abs=0.5 * resolution + 1.5e-4)
    assert res.p_values["outer_race"] < 1e-4
    assert res.line_deviation_percent == pytest.approx(100 * (res.speed_scale - 1))


def test_alpha_sets_the_threshold_and_the_scores_are_minus_ten_log_p():
    x = np.random.default_rng(11).normal(size=N)
    for alpha in (0.01, 0.2):
        res = jb.diagnose(x, FS, FR, CWRU, jb.DiagnosisSettings(alpha=alpha))
        assert res.scores["normal"] == pytest.approx(-10 * math.log10(alpha / 3))
        for fam, p in res.p_values.items():
            assert res.scores[fam] == pytest.approx(-10 * math.log10(p), abs=1e-9)
        called = min(res.p_values.values()) < alpha / 3
        assert (res.fault != "normal") == called
    with pytest.raises(ValueError, match="alpha"):
        jb.DiagnosisSettings(alpha=1.5)
    with pytest.raises(ValueError, match="methods"):
        jb.DiagnosisSettings(methods=("kurtogram", "mystery"))


def test_kurtogram_taper_removes_the_end_jump():
    # The FFT sees a record as periodic: untapered, the jump from its last sample to its
    # first is an impulse in every band, and the top band wins with a huge SK on every
    # shipped CWRU excerpt. Tapered, the band moves and SK falls by a factor > 20.
    for name in ("inner", "outer", "ball"):
        rec = jb.example_recording(name)
        raw = jb.kurtogram(rec.signal, rec.fs, max_level=6, taper=0.0)
        tapered = jb.kurtogram(rec.signal, rec.fs, max_level=6)
        assert float(raw.best_hi) == rec.fs / 2 and float(raw.best_sk) > 200, name
        assert float(tapered.best_sk) < float(raw.best_sk) / 20, name
    # Gaussian noise with a large end mismatch (a trend): tapered, no band stands out
    # above what a straight noise record gives.
    rng = np.random.default_rng(5)
    x = rng.normal(size=48_000) + np.linspace(0.0, 50.0, 48_000)
    assert float(jb.kurtogram(x, FS, max_level=4, taper=0.0, fmin=500.0).best_sk) > 5.0
    assert abs(float(jb.kurtogram(x, FS, max_level=4, fmin=500.0).best_sk)) < 0.3


def test_default_band_edges_are_raised_cosine_with_minus_6_db_at_the_edges():
    f = np.array([900.0, 950.0, 1000.0, 1050.0, 1500.0, 2000.0, 2100.0])
    g = np.asarray(jb.band_gain(f, 1000.0, 2000.0))  # edge 10 % of 1000 Hz = 100 Hz
    np.testing.assert_allclose(g, [0.0, 0.0, 0.5, 1.0, 1.0, 0.5, 0.0], atol=1e-12)
    brick = np.asarray(jb.band_gain(f, 1000.0, 2000.0, 0.0))
    np.testing.assert_array_equal(brick, [0, 0, 1, 1, 1, 1, 0])


@pytest.mark.parametrize("rpm", [1797.0, 3000.0])
def test_false_alarm_rate_on_noise_and_on_shaft_modulated_noise(rpm):
    # 40 records each of white noise, and of noise modulated once per revolution (a
    # healthy machine's shaft harmonics in the envelope, no bearing line), at alpha = 0.1
    # (where a null too liberal shows: at 0.01, 3 alarms in 40 pass with probability
    # 0.86 were the rate five times alpha). Expected alarms: at most 4 per set;
    # P(more than 10) = 1.5e-3 at a rate of 0.1, 0.69 at 0.3. At 3000 rpm the lines
    # reach 850 Hz: narrow bands whose SES does not carry them must not be chosen, and
    # a comb stretched onto one shaft harmonic must not count it.
    rng = np.random.default_rng(int(rpm))
    t = np.arange(N) / FS
    fr = rpm / 60
    burst = 1 + 3 * np.exp(-((np.mod(fr * t, 1.0) - 0.5) ** 2) / (2 * 0.03**2))
    for name, make in (("noise", lambda: rng.normal(size=N)),
                       ("shaft-modulated", lambda: rng.normal(size=N) * burst)):
        settings = jb.DiagnosisSettings(alpha=0.1)
        alarms = sum(jb.diagnose(make(), FS, fr, CWRU, settings).fault != "normal"
                     for _ in range(40))
        assert alarms <= 10, (name, rpm, alarms)


def test_one_discrete_line_that_is_not_the_bearings_names_no_family():
    # Noise in bursts at 120 Hz (twice the mains frequency; no bearing line): its squared
    # envelope has lines at 120 Hz and harmonics, and 480 Hz falls on 3 BPFI x 0.986 at
    # 1797 rpm. The comb alone calls that inner race (p ~1e-17 to 1e-29 on these three
    # records); with the largest line set aside nothing remains, BPFI itself holds no
    # line, and the intersection-union p-value calls every record normal.
    t = np.arange(N) / FS
    mod = 1 + 3 * np.exp(-((np.mod(120.0 * t, 1.0) - 0.5) ** 2) / (2 * 0.03**2))
    rng = np.random.default_rng(0)
    xs = rng.normal(size=(3, N)) * mod
    for res in jb.diagnose_batch(xs, FS, FR, CWRU):
        ev = res.evidence["inner_race"]
        assert ev["p_value_comb"] < 1e-10  # the comb alone is fooled
        assert ev["p_value_without_largest_line"] > 1e-2
        assert ev["p_value_first_line"] > 1e-2
        second = min(1.0, 2 * min(ev["p_value_without_largest_line"],
                                  ev["p_value_first_line"]))
        assert res.p_values["inner_race"] == pytest.approx(max(ev["p_value_comb"], second))
        assert res.fault == "normal"
