"""The diagnosis pipeline of `jaxbearing.diagnose` in NumPy/SciPy, for the benchmark peer.

Same steps and settings, written again with loops and SciPy: cepstrum pre-whitening,
kurtogram of the Tukey-tapered record (FFT form, same band tree and eligibility), squared
envelope spectrum of the selected band with raised-cosine edges (`scipy.signal.hilbert` on
the FFT band-passed signal), and the comb test of each family: a loop over speed factors,
the median floor of every second bin, shaft harmonics left out, the same Monte Carlo
null (the same seeded NumPy draws) and the same intersection-union p-value per family.
`tests/dynamics/test_reference_model.py` checks that it gives the same p-values as
jaxbearing.
"""

import math

import numpy as np
import scipy.signal


def prewhiten(x):
    spec = np.fft.fft(x - x.mean())
    mag = np.abs(spec)
    white = spec / np.maximum(mag, 1e-12 * mag.max())
    white[0] = 0.0
    return np.real(np.fft.ifft(white))


def kurtogram_best(x, fs, max_level=6, min_bw=750.0, fmin=500.0, fmax_frac=0.45, taper=0.02):
    n = x.size
    x = x - x.mean()
    spec = np.fft.fft(x * scipy.signal.windows.tukey(n, taper))
    best = (-np.inf, 0.0, 0.0)
    fmax = fmax_frac * fs
    for k in range(max_level + 1):
        widths = [fs / 2 ** (k + 1)] + ([fs / (3 * 2**k)] if k >= 1 else [])
        for width in widths:
            count = int(round((fs / 2) / width))
            bins = max(int(np.floor(width / fs * n)), 2)
            for i in range(count):
                lo, hi = i * width, (i + 1) * width
                if hi - lo < min_bw - 1e-9 or lo < fmin - 1e-9 or hi > fmax + 1e-9:
                    continue
                b0 = int(np.floor(lo / fs * n))
                e = np.abs(np.fft.ifft(spec[b0:b0 + bins])) ** 2
                sk = np.mean(e**2) / np.mean(e) ** 2 - 2.0
                if sk > best[0]:
                    best = (sk, lo, hi)
    return best


def squared_envelope_spectrum(x, fs, lo, hi, edge_fraction=0.1):
    n = x.size
    f = np.fft.rfftfreq(n, 1 / fs)
    spec = np.fft.rfft(x - x.mean())
    edge = edge_fraction * (hi - lo)

    def ramp(u):
        return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))

    spec *= ramp((f - lo) / edge + 0.5) * ramp((hi - f) / edge + 0.5)
    band = np.fft.irfft(spec, n)
    env = np.abs(scipy.signal.hilbert(band)) ** 2
    env -= env.mean()
    w = np.hanning(n)
    return f, np.abs(np.fft.rfft(env * w)) * 2 / w.sum()


def _windows(power, centres, hw):
    size = 2 * hw + 1
    wins, cidx = [], []
    for c in centres:
        k = int(round(c))
        start = min(max(k - hw, 0), power.size - size)
        wins.append(power[start:start + size])
        cidx.append(k - start)
    return [math.log(2) * w / np.median(w[::2]) for w in wins], cidx


def shaft_lines(power, df, shaft_hz, scales, n_shaft, hw, present_above=10.0):
    """The shaft's factor (harmonics 1-3, sum of log(1 + u) at the nearest bins) and
    which of its first n_shaft harmonics stand above present_above within h/3 + 1 bins."""
    centres = np.arange(1, n_shaft + 1) * shaft_hz / df
    u, cidx = _windows(power, centres, hw)
    size = 2 * hw + 1
    best, scale = -np.inf, None
    for s in scales:
        total = 0.0
        for i in range(3):
            j = min(max(cidx[i] + int(round(centres[i] * s)) - int(round(centres[i])), 0),
                    size - 1)
            total += math.log1p(u[i][j])
        if total > best:
            best, scale = total, s
    present = []
    for i, c in enumerate(centres):
        at = int(round(c * scale)) - int(round(c)) + cidx[i]
        reach = math.ceil((i + 1) / 3 + 1)
        lo, hi = max(at - reach, 0), min(at + reach, size - 1)
        present.append(bool(np.max(u[i][lo:hi + 1]) > present_above) if lo <= hi else False)
    return scale, present


def keep_mask(df, shaft_hz, orders, scales, shaft_scale, present, guard_bins=2.0):
    keep = np.ones((len(scales), len(orders)))
    for a, s in enumerate(scales):
        for b, o in enumerate(orders):
            pos = o * s * shaft_hz
            for h, there in enumerate(present, start=1):
                if there and abs(pos - h * shaft_hz * shaft_scale) <= (guard_bins + h / 3) * df:
                    keep[a, b] = 0.0
    return keep


def comb(power, centres, scales, hw, keep):
    """max over scales of the sum over the kept lines of ln2 * max3(P) / median(P[::2]);
    the same without each scale's largest line; the first line alone."""
    best, best_s, drop, first = -np.inf, None, -np.inf, -np.inf
    size = 2 * hw + 1
    u, cidx = _windows(power, centres, hw)
    for a, s in enumerate(scales):
        vals = []
        for b, (ui, ci, c) in enumerate(zip(u, cidx, centres)):
            j = min(max(ci + int(round(c * s)) - int(round(c)), 1), size - 2)
            vals.append(keep[a, b] * max(ui[j - 1], ui[j], ui[j + 1]))
        total = sum(vals)
        drop, first = max(drop, total - max(vals)), max(first, vals[0])
        if total > best:
            best, best_s = total, s
    return best, best_s, drop, first


def log_p(t, null):
    null = np.sort(null)
    q90 = null[int(0.9 * null.size)]
    beta = np.mean(null[null > q90] - q90)
    if t <= q90:
        return math.log((1 + np.sum(null >= t)) / (null.size + 1))
    return min(math.log(0.1) - (t - q90) / beta, math.log(0.1))


def diagnose(x, fs, shaft_hz, family_orders, alpha=0.01, search=0.03, steps=401,
             draws=2000, seed=0, floor_hz=20.0):
    """p-values of the families with comb orders `family_orders` (dict), the verdict and
    the band."""
    x = prewhiten(np.asarray(x, float))
    top = max(max(o) for o in family_orders.values())
    edge = top * shaft_hz * (1 + search) + floor_hz  # bands at least 1.5 x the top edge
    sk, lo, hi = kurtogram_best(x, fs, min_bw=max(750.0, 1.5 * edge))
    f, ses = squared_envelope_spectrum(x, fs, lo, hi)
    power = ses**2
    df = f[1] - f[0]
    scales = 1 + search * np.linspace(-1, 1, steps)
    hw = int(16 * math.ceil(max(floor_hz / df, search * top * shaft_hz / df + 2) / 16))
    n_shaft = int(math.ceil(top * (1 + search))) + 1
    shaft_scale, present = shaft_lines(power, df, shaft_hz, scales, n_shaft, hw)
    n_lines = max(len(o) for o in family_orders.values())
    rng = np.random.default_rng(seed)
    shape = (draws, n_lines, 2 * hw + 3)
    z = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    null_win = np.abs(0.5 * z[..., 1:-1] - 0.25 * (z[..., :-2] + z[..., 2:])) ** 2
    p = {}
    for name, orders in family_orders.items():
        centres = np.asarray(orders) * shaft_hz / df
        keep = keep_mask(df, shaft_hz, orders, scales, shaft_scale, present)
        t, _, t_drop, t_first = comb(power, centres, scales, hw, keep)
        null, null_drop, null_first = [], [], []
        # Each line in a window of its own, centred at bin hw; vectorised over scales.
        idx = [np.clip(hw + np.round(c * scales).astype(int) - int(round(c)), 1, 2 * hw - 1)
               for c in centres]
        for d in range(draws):
            u = [math.log(2) * null_win[d, i] / np.median(null_win[d, i, ::2])
                 for i in range(len(orders))]
            vals = np.stack([keep[:, b] * np.maximum.reduce([ui[j - 1], ui[j], ui[j + 1]])
                             for b, (ui, j) in enumerate(zip(u, idx))], axis=1)
            total = vals.sum(axis=1)
            null.append(float(np.max(total)))
            null_drop.append(float(np.max(total - vals.max(axis=1))))
            null_first.append(float(np.max(vals[:, 0])))
        # Intersection-union: the comb's p, or twice the smaller of the comb without its
        # largest line and of the first line alone, whichever is larger.
        second = min(log_p(t_drop, np.asarray(null_drop)),
                     log_p(t_first, np.asarray(null_first))) + math.log(2)
        p[name] = math.exp(max(log_p(t, np.asarray(null)), min(second, 0.0)))
    level = alpha / 3
    significant = [k for k in p if p[k] < level]
    fault = min(significant, key=p.get) if significant else "normal"  # (no edge case here)
    return fault, p, (lo, hi)
