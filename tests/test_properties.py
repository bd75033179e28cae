"""Property-based tests (hypothesis): loaders, signal functions, PSO bounds and the Paris
inputs, on inputs drawn anywhere. Each call ends in a correct result (its invariants are
checked) or a clear `ValueError`/`TypeError`/`FileNotFoundError`; never another
exception, a hang, or a NaN in a result."""

import io
import zipfile

import jax.numpy as jnp
import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, example, given, settings, strategies as st

import jaxbearing as jb


CLEAR = (ValueError, TypeError, FileNotFoundError)
FAST = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def num(lo, hi):
    """Floats in [lo, hi], and one time in ten NaN or an infinity."""
    special = st.sampled_from([np.nan, np.inf, -np.inf])
    return st.integers(0, 9).flatmap(lambda k: special if k == 0 else st.floats(lo, hi))


def _valid_recording(rec):
    assert isinstance(rec, jb.Recording)
    assert rec.signal.ndim == 1 and rec.signal.size >= 16
    assert np.all(np.isfinite(rec.signal))
    assert np.isfinite(rec.fs) and rec.fs > 0
    assert rec.rpm is None or (np.isfinite(rec.rpm) and rec.rpm > 0)


def _load_or_clear_error(path, **kwargs):
    try:
        rec = jb.load_recording(path, **kwargs)
    except CLEAR as err:
        assert str(err), "an error must say something"
        assert "\n" not in str(err).strip(), "one line"
        return None
    _valid_recording(rec)
    return rec


# --- loaders -------------------------------------------------------------------------------


@FAST
@given(data=st.binary(max_size=2048), suffix=st.sampled_from([".npz", ".mat", ".csv"]))
def test_random_bytes_never_crash_a_loader(tmp_path_factory, data, suffix):
    path = tmp_path_factory.mktemp("bytes") / f"12k_Drive_End_B007_0_118{suffix}"
    path.write_bytes(data)
    _load_or_clear_error(path)


def _cwru_bytes(n, rpm=1797.0):
    buf = io.BytesIO()
    rng = np.random.default_rng(n)
    scipy.io.savemat(buf, {"X118_DE_time": rng.normal(size=(n, 1)), "X118RPM": [[rpm]]})
    return buf.getvalue()


def _npz_bytes(**arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@FAST
@example(fraction=1.0, kind="mat")
@example(fraction=1.0, kind="npz")
@given(fraction=st.floats(0.0, 1.0), kind=st.sampled_from(["mat", "npz"]))
def test_truncated_files_are_clear_errors_or_whole(tmp_path_factory, fraction, kind):
    whole = (_cwru_bytes(4000) if kind == "mat"
             else _npz_bytes(acceleration=np.random.default_rng(0).normal(size=4000),
                             fs=48_000.0, rpm=1797.0))
    cut = whole[: int(fraction * len(whole))]
    path = tmp_path_factory.mktemp("cut") / f"12k_Drive_End_B007_0_118.{kind}"
    path.write_bytes(cut)
    rec = _load_or_clear_error(path)
    if rec is not None and len(cut) < len(whole):
        # a partial file may load only if what it returns is whole
        assert rec.signal.size == 4000


@FAST
@example(shape=[40], poison=None, rpm=1797.0)
@example(shape=[40, 1], poison=None, rpm=1797.0)
@given(shape=st.lists(st.integers(0, 40), min_size=0, max_size=3),
       poison=st.sampled_from([None, np.nan, np.inf, -np.inf]),
       rpm=st.sampled_from([1797.0, 0.0, -5.0, np.nan]))
def test_wrong_shapes_and_nonfinite_values(tmp_path_factory, shape, poison, rpm):
    rng = np.random.default_rng(1)
    values = rng.normal(size=shape)
    if poison is not None and values.size:
        values.flat[values.size // 2] = poison
    folder = tmp_path_factory.mktemp("shape")
    scipy.io.savemat(folder / "12k_Drive_End_B007_0_118.mat",
                     {"X118_DE_time": values, "X118RPM": [[rpm]]})
    np.savez(folder / "sim.npz", acceleration=values, fs=48_000.0, rpm=rpm)
    for path in (folder / "12k_Drive_End_B007_0_118.mat", folder / "sim.npz"):
        rec = _load_or_clear_error(path)
        if rec is not None:
            assert poison is None and rpm > 0
            assert rec.signal.size == values.size


def test_npz_holding_pickled_objects_is_refused(tmp_path):
    path = tmp_path / "p.npz"
    with zipfile.ZipFile(path, "w") as z:
        buf = io.BytesIO()
        np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        z.writestr("acceleration.npy", buf.getvalue())
        buf = io.BytesIO()
        np.save(buf, np.float64(48_000.0))
        z.writestr("fs.npy", buf.getvalue())
    with pytest.raises(ValueError, match="p.npz"):
        jb.load_recording(path)


# --- signal functions -----------------------------------------------------------------------

LENGTHS = st.one_of(st.sampled_from([0, 1, 2, 3, 7, 16, 97, 127, 997, 1024, 4096]),
                    st.integers(0, 3000))
DTYPES = st.sampled_from([np.float64, np.float32, np.int32])
FREQS = num(-2e4, 4e4)


def _valid_band(band, fs) -> bool:
    return band is None or bool(np.all(np.isfinite(band)) and 0 <= band[0] < band[1]
                                <= fs / 2)


@FAST
@example(n=4096, dtype=np.float64, fs=12_000.0, band=(1000.0, 3000.0), squared=True,
         poison=None)
@example(n=97, dtype=np.int32, fs=1.0, band=None, squared=False, poison=None)
@example(n=2**20 + 7, dtype=np.float32, fs=48_000.0, band=(2000.0, 20_000.0), squared=True,
         poison=None)
@given(n=LENGTHS, dtype=DTYPES, fs=st.sampled_from([0.0, -1.0, 1.0, 12_000.0, np.nan]),
       band=st.one_of(st.none(), st.tuples(FREQS, FREQS)), squared=st.booleans(),
       poison=st.sampled_from([None, None, None, np.nan, np.inf]))
def test_envelope_spectrum_anywhere(n, dtype, fs, band, squared, poison):
    x = (np.random.default_rng(n).normal(size=n) * 100).astype(dtype)
    if poison is not None and n and dtype != np.int32:
        x[n // 2] = poison
    poisoned = not np.all(np.isfinite(x))
    valid = n >= 3 and bool(np.isfinite(fs) and fs > 0) and _valid_band(band, fs)
    try:
        f, a = jb.envelope_spectrum(x, fs, band, squared=squared)
    except CLEAR:
        assert poisoned or not valid
        return
    assert valid and not poisoned  # what is refused is exactly what is bad
    assert f.shape == a.shape == (n // 2 + 1,)
    assert np.all(np.isfinite(np.asarray(a))) and np.all(np.asarray(a) >= 0)
    assert f[0] == 0 and f[-1] <= fs / 2 + 1e-9
    if band is not None and band[1] - band[0] > 4 * fs / n:
        assert np.max(np.asarray(a)) > 0  # a noise band has an envelope


@FAST
@example(n=997, dtype=np.float32, poison=False)
@given(n=LENGTHS, dtype=DTYPES, poison=st.booleans())
def test_time_features_anywhere(n, dtype, poison):
    x = (np.random.default_rng(n).normal(size=n) * 10).astype(dtype)
    if poison and n and dtype != np.int32:
        x[0] = np.nan
    bad = n < 2 or np.ptp(x) == 0 or not np.all(np.isfinite(x))
    try:
        feats = jb.time_features(jnp.asarray(x))
    except CLEAR:
        assert bad
        return
    assert not bad
    values = np.asarray([np.asarray(v) for v in feats.values()], dtype=float)
    assert np.all(np.isfinite(values)), feats
    assert float(feats["rms"]) == pytest.approx(np.sqrt(np.mean(x.astype(float) ** 2)),
                                                rel=1e-5)


@FAST
@example(n=6000, fs=12_000.0, level=4)
@given(n=st.sampled_from([0, 1, 5, 100, 1000, 4096, 6000]),
       fs=st.sampled_from([0.0, 1000.0, 12_000.0]),
       level=st.integers(-1, 5))
def test_kurtogram_anywhere(n, fs, level):
    x = np.random.default_rng(n).normal(size=n)
    valid = level >= 0 and fs > 0 and n >= 12 * 2**level
    try:
        kg = jb.kurtogram(x, fs, max_level=level)
    except CLEAR:
        assert not valid
        return
    assert valid
    lo, hi = float(kg.best_lo), float(kg.best_hi)
    assert 0 <= lo < hi <= fs / 2 + 1e-9
    assert np.isfinite(float(kg.best_sk))


@FAST
@example(lo=100.0, hi=2000.0)
@given(lo=FREQS, hi=FREQS)
def test_peak_in_band_anywhere(lo, hi):
    f = np.fft.rfftfreq(1000, 1 / 12_000.0)
    amp = np.random.default_rng(0).random(f.size)
    try:
        freq, a = jb.peak_in_band(f, amp, lo, hi)
    except CLEAR:
        inside = np.any((f >= lo) & (f <= hi)) if np.isfinite(lo) and np.isfinite(hi) else 0
        assert not (lo <= hi and inside)
        return
    assert lo - 6.0 <= float(freq) <= hi + 6.0  # within half a bin of the band (12 Hz bins)
    assert float(a) == amp[(f >= lo) & (f <= hi)].max()


# --- PSO bounds ------------------------------------------------------------------------------

BOUND = num(-1e3, 1e3)


def _sphere(x):
    return jnp.sum((x - 0.3) ** 2)


@FAST
@example(lower=(0.1, 1e-3), upper=(2.0, 10.0), log=(False, True))
@given(lower=st.tuples(BOUND, BOUND), upper=st.tuples(BOUND, BOUND),
       log=st.tuples(st.booleans(), st.booleans()))
def test_pso_bounds_anywhere(lower, upper, log):
    import jax

    lo, hi, lg = np.array(lower), np.array(upper), np.array(log)
    valid = bool(np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)
                 and not np.any(lg & (lo <= 0)))
    try:
        sol = jb.run_pso(_sphere, lo, hi, key=jax.random.key(0), n_iterations=2,
                         swarm=jb.ParticleSwarm(n_particles=6), log_scale=lg)
    except CLEAR:
        assert not valid
        return
    assert valid
    x = np.asarray(sol.x)
    assert np.all(np.isfinite(x)) and np.isfinite(float(sol.value))
    assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
    # the reported value is the objective at the reported point, and the best seen
    assert float(sol.value) == pytest.approx(float(_sphere(jnp.asarray(x))), rel=1e-12)
    assert float(sol.value) <= min(sol.history_best) + 1e-12


# --- Paris inputs ----------------------------------------------------------------------------

TINY = float(np.finfo(np.float64).tiny)  # sizes below are refused (XLA flushes subnormals)


@FAST
@example(m=3.8, log_c=-22.33, dsigma=75.0, a0=0.01, cycles=1500.0)
@example(m=2.0, log_c=-10.0, dsigma=75.0, a0=0.01, cycles=1e6)
@given(m=num(-2, 8), log_c=num(-40, 0), dsigma=num(-10, 200), a0=num(-0.01, 0.1),
       cycles=num(-100, 1e6))
def test_paris_crack_anywhere(m, log_c, dsigma, a0, cycles):
    valid = bool(np.isfinite(m) and np.isfinite(log_c) and np.isfinite(dsigma) and dsigma > 0
                 and np.isfinite(a0) and a0 >= TINY and np.isfinite(cycles) and cycles >= 0)
    try:
        a = float(jb.paris_crack(cycles, m, np.exp(log_c), dsigma, a0))
    except CLEAR:
        assert not valid
        return
    assert valid and not np.isnan(a)
    assert a >= a0 * (1 - 1e-12) or a == np.inf


@FAST
@example(m=3.8, log_c=-22.33, dsigma=75.0, a0=0.01, threshold=0.05)
# a subnormal a0, flushed to zero by XLA:CPU: refused (it gave a crack of 0 m)
@example(m=1.0, log_c=-15.0, dsigma=1.0, a0=1.1125369292536007e-308, threshold=0.125)
@given(m=num(1, 6), log_c=num(-30, -15), dsigma=num(-10, 200), a0=num(-0.01, 0.1),
       threshold=num(-0.01, 0.2))
def test_paris_cycles_to_anywhere(m, log_c, dsigma, a0, threshold):
    valid = bool(np.isfinite(m) and np.isfinite(log_c) and np.isfinite(dsigma) and dsigma > 0
                 and np.isfinite(a0) and a0 >= TINY and np.isfinite(threshold)
                 and threshold >= TINY)
    try:
        n = float(jb.paris_cycles_to(threshold, m, np.exp(log_c), dsigma, a0))
    except CLEAR:
        assert not valid
        return
    assert valid and not np.isnan(n)
    if np.isfinite(n) and n > 0:  # the closed forms are each other's inverse
        a = float(jb.paris_crack(n, m, np.exp(log_c), dsigma, a0))
        # (checked in cycles: near the blow-up a(N) is too steep to compare sizes)
        back = float(jb.paris_cycles_to(a, m, np.exp(log_c), dsigma, a0))
        assert back == pytest.approx(n, rel=1e-9)


@FAST
@given(data=st.data(), size=st.integers(0, 12), shuffle=st.booleans())
def test_paris_measurements_anywhere(data, size, shuffle):
    cycles = sorted(data.draw(st.lists(num(-10, 1e4), min_size=size, max_size=size,
                                       unique=True)))
    crack = data.draw(st.lists(num(-0.01, 0.1), min_size=size, max_size=size))
    if shuffle:
        cycles = cycles[::-1]
    _check_measurements(cycles, crack)


@pytest.mark.parametrize("cycles, crack", [([0.0, 100.0, 200.0], [0.01, 0.011, 0.013]),
                                           ([0.0, 100.0], [0.01, 0.02]),
                                           ([0.0, 100.0, 200.0], [0.03, 0.02, 0.01])])
def test_paris_measurements_examples(cycles, crack):
    _check_measurements(cycles, crack)


def _check_measurements(cycles, crack):
    c, a = np.asarray(cycles, float), np.asarray(crack, float)
    valid = bool(c.shape == a.shape and c.size >= 3 and np.all(np.isfinite(c))
                 and np.all(np.isfinite(a)) and np.all(c >= 0) and np.all(np.diff(c) > 0)
                 and np.all(a > 0) and np.polyfit(c, np.log(a), 1)[0] > 0)
    try:
        c2, a2 = jb.validate_measurements(cycles, crack, growing=True)
    except CLEAR:
        assert not valid
        return
    assert valid
    assert np.array_equal(c2, c) and np.array_equal(a2, a)


@FAST
@example(threshold=0.05, now=1500.0, step=1.0)
@given(threshold=num(-1, 1), now=st.floats(-100, 3000),
       step=st.sampled_from([0.0, 1.0, 50.0]))
def test_rul_samples_anywhere(threshold, now, step):
    import jax

    n = 16
    post = {"m": np.full(n, 3.8), "log_c": np.full(n, -22.33), "s": np.full(n, 0.01),
            "a0": np.full(n, 0.01)}
    valid = bool(np.isfinite(threshold) and threshold > 0 and now >= 0 and step > 0)
    try:
        rul = jb.rul_samples(post, now, threshold, 75.0, key=jax.random.key(0), step=step)
    except CLEAR:
        assert not valid
        return
    assert valid
    assert rul.shape == (n,)
    assert not np.any(np.isnan(rul)) and np.all(rul >= 0)
    exact = jb.rul_samples(post, now, threshold, 75.0, noise=False)
    if threshold <= 0.01:  # at or below a0: failed already
        assert np.all(exact == 0)
