"""The diagnosis pipeline of `jaxbearing.diagnose` in NumPy/SciPy, for the benchmark peer.

Same steps and settings, written again with loops and SciPy: cepstrum pre-whitening,
kurtogram of the Tukey-tapered record (FFT form, same band tree and eligibility), squared
envelope spectrum of the selected band with raised-cosine edges (`scipy.signal.hilbert` on
the FFT band-passed signal), and the comb test of each family: a loop over speed factors,
the median floor of every second bin, and the same Monte Carlo null (the same seeded
NumPy draws). `tests/dynamics/test_reference_model.py` checks that it gives the same
p-values as jaxbearing.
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


def comb(power, centres, scales, hw):
    """max over scales of the sum over lines of ln2 * max3(P) / median(P[::2]) per window."""
    best, best_s = -np.inf, None
    size = 2 * hw + 1
    wins, cidx = [], []
    for c in centres:
        k = int(round(c))
        start = min(max(k - hw, 0), power.size - size)
        wins.append(power[start:start + size])
        cidx.append(k - start)
    u = [math.log(2) * w / np.median(w[::2]) for w in wins]
    for s in scales:
        total = 0.0
        for ui, ci, c in zip(u, cidx, centres):
            j = min(max(ci + int(round(c * s)) - int(round(c)), 1), size - 2)
            total += max(ui[j - 1], ui[j], ui[j + 1])
        if total > best:
            best, best_s = total, s
    return best, best_s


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
    sk, lo, hi = kurtogram_best(x, fs)
    f, ses = squared_envelope_spectrum(x, fs, lo, hi)
    power = ses**2
    df = f[1] - f[0]
    scales = 1 + search * np.linspace(-1, 1, steps)
    top = max(max(o) for o in family_orders.values())
    hw = int(16 * math.ceil(max(floor_hz / df, search * top * shaft_hz / df + 2) / 16))
    n_lines = max(len(o) for o in family_orders.values())
    rng = np.random.default_rng(seed)
    shape = (draws, n_lines, 2 * hw + 3)
    z = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    null_win = np.abs(0.5 * z[..., 1:-1] - 0.25 * (z[..., :-2] + z[..., 2:])) ** 2
    p = {}
    for name, orders in family_orders.items():
        centres = np.asarray(orders) * shaft_hz / df
        t, _ = comb(power, centres, scales, hw)
        null = []
        # Each line in a window of its own, centred at bin hw; vectorised over scales.
        idx = [np.clip(hw + np.round(c * scales).astype(int) - int(round(c)), 1, 2 * hw - 1)
               for c in centres]
        for d in range(draws):
            u = [math.log(2) * null_win[d, i] / np.median(null_win[d, i, ::2])
                 for i in range(len(orders))]
            total = sum(np.maximum.reduce([ui[j - 1], ui[j], ui[j + 1]])
                        for ui, j in zip(u, idx))
            null.append(float(np.max(total)))
        p[name] = math.exp(log_p(t, np.asarray(null)))
    level = alpha / 3
    significant = [k for k in p if p[k] < level]
    fault = min(significant, key=p.get) if significant else "normal"
    return fault, p, (lo, hi)
