"""The shaft speed from the record's own spectrum: a harmonic sum near a guess.

A rotating shaft's unbalance and misalignment put lines at its speed and harmonics in the
raw vibration spectrum. Their sum, `sum_k log(1 + u(k f))` over the first `harmonics`
harmonics of a candidate speed `f` (`u`: each harmonic's power over the median of its
neighbourhood), peaks at the shaft speed. Searched over the whole plausible range it
locks on other line families as well: on the 41 CWRU records, searched over 10-70 Hz, it
found the shaft within 1 % on about half (20-22 of 41; 1.8 and 2 times the speed on the
others), so `estimate_shaft_speed` refines a guess within `+-search` (default 10 %): the
file's rpm, a nominal speed, or the user's.

Without a guess, `find_shaft_speed` searches a wide range with two changes that make the
harmonic sum prefer the shaft (`_find_core`): each harmonic's term is capped (a few very
strong lines of another family cannot outweigh many present harmonics), and a candidate
is replaced by its half or third where that sub-multiple's own harmonics (those that are
not harmonics of the candidate) are there too (the fan-end sensor's even harmonics
otherwise fit twice the speed). The coarse speed is then refined by
`estimate_shaft_speed` within +-0.5 %.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


class ShaftSpeedEstimate(eqx.Module):
    """The harmonic-sum estimate of a shaft speed.

    - `shaft_hz`: the estimate (Hz).
    - `guess_hz`, `search`: it was searched within `guess_hz (1 +- search)`.
    - `harmonic_power`: the normalised power `u` of harmonics 1..K at the estimate
      (Exp(1) in a bin without a line; at the chosen speed, the best of many candidates,
      it is biased upwards).
    - `harmonics_found`: the harmonic numbers (1-based) whose `u` exceeds 10 (about
      4.5e-5 per bin without a line).
    - `at_search_edge`: the estimate lies within a bin of the search's edge (the speed may
      lie outside).
    - `range_hz`: for `find_shaft_speed`, the range searched without a guess (then
      `guess_hz` is the coarse speed of that search, refined within `+-search`), and
      `submultiple`: 2 or 3 where the coarse search's best candidate was replaced by its
      half or third; `at_search_edge` is then true at the range's edge (the refinement's
      own edge is not flagged: it spans a few bins only). None and 1 for
      `estimate_shaft_speed`.

    `reliable`: at least 2 harmonics found, their numbers with no common divisor (even
    harmonics alone are as well those of twice the speed, mains harmonics at 2 and 4 fr
    those of 60 Hz, harmonics 5 and 10 those of 5 times the speed), and not at the edge;
    for `find_shaft_speed`, the fundamental among them (without a guess, a series
    without its first line fits a multiple of the speed, or the mains, as well).
    """

    shaft_hz: float
    guess_hz: float
    search: float
    harmonic_power: jax.Array
    harmonics_found: tuple
    at_search_edge: bool
    range_hz: tuple | None = None
    submultiple: int = 1

    @property
    def reliable(self) -> bool:
        found = self.harmonics_found
        fundamental = self.range_hz is None or 1 in found  # without a guess: required
        return (len(found) >= 2 and math.gcd(*found) == 1 and not self.at_search_edge
                and fundamental)


def _harmonic_sum(power, df, candidates, harmonics, floor_bins):
    """Scores of `candidates` (Hz) and the normalised power of each harmonic's nearest
    bin of the spectrum `power`, bins `df` apart: `(S,)`, `(S, K)`. (A max
    over neighbouring bins would flatten the score over +-1 bin of the fundamental, and its
    argmax would sit at the plateau's low end.)"""
    n = power.shape[-1]
    k = jnp.arange(1, harmonics + 1, dtype=float)
    centre = jnp.round(k * jnp.mean(candidates) / df).astype(int)  # (K,)
    # One floor per harmonic: the median of its neighbourhood, which spans the search.
    span = 2 * floor_bins + 1
    start = jnp.clip(centre - floor_bins, 0, n - span)
    win = jax.vmap(lambda s: jax.lax.dynamic_slice_in_dim(power, s, span))(start)
    floor = jnp.median(win, axis=-1)  # (K,)
    idx = jnp.round(candidates[:, None] * k[None, :] / df).astype(int)  # (S, K)
    u = jnp.log(2.0) * power[jnp.clip(idx, 0, n - 1)] / floor[None, :]
    return jnp.sum(jnp.log1p(u), axis=-1), u


def estimate_shaft_speed(x, fs: float, guess_hz: float, search: float = 0.10,
                         harmonics: int = 10) -> ShaftSpeedEstimate:
    """Refine a shaft speed from the record's raw spectrum (see the module docstring).

    **Arguments:**

    - `x`: the record (1-D, at least 20 shaft revolutions).
    - `fs`: its sampling rate (Hz).
    - `guess_hz`: the speed to refine (Hz), e.g. the file's rpm / 60 or a nominal speed.
    - `search`: the relative half-width of the search (0 < search <= 0.3; default 0.1).
    - `harmonics`: how many shaft harmonics are summed (default 10).

    On the 41 CWRU records in `../shared/data`, guessed at the nominal speed of their load,
    it falls within 0.11 % (10 s) and 0.15 % (5 s) of the file's rpm on 40, and 1.35 %
    above it on OR007@12_1, whose BPFO comb also puts the speed 1.25-1.56 % above the
    file's. Shorter records are biased: at 2 s, 31 of 41 within 0.2 % and 38 within
    1.02 % (strong lines that are not shaft harmonics, and the wide main lobes of strong
    harmonics, pull the sum; the 1 % check of the command line therefore allows at least
    one bin of the fundamental, `fs / n`).
    """
    x = jnp.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {x.shape}")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive number, got {fs}")
    if not (np.isfinite(guess_hz) and guess_hz > 0):
        raise ValueError(f"guess_hz must be a positive number of Hz, got {guess_hz}")
    if not 0 < search <= 0.3:
        raise ValueError(f"search must be in (0, 0.3], got {search}")
    if not (isinstance(harmonics, int) and harmonics >= 1):
        raise ValueError(f"harmonics must be a positive integer, got {harmonics!r}")
    n = x.shape[0]
    df = fs / n
    top = harmonics * guess_hz * (1 + search)
    if top + 2.0 > fs / 2:
        raise ValueError(f"the {harmonics} shaft harmonics of {guess_hz * 60:g} rpm reach "
                         f"{top:.4g} Hz, above fs/2 = {fs / 2:g} Hz")
    if n / fs * guess_hz * (1 - search) < 20:
        raise ValueError(f"the record holds {n / fs * guess_hz * (1 - search):.3g} "
                         f"revolutions at {guess_hz * (1 - search) * 60:g} rpm (the search's "
                         "low end); at least 20 are needed")
    if not bool(jnp.all(jnp.isfinite(x))):
        raise ValueError("x holds NaN or inf")
    # Candidates half a bin of the top harmonic apart; each harmonic's floor window
    # spans the search at that harmonic and 2 Hz either side. Both sizes are rounded up
    # (candidates: at least 2048, a multiple of 1024; floor window: a multiple of 64 bins)
    # so that nearby guesses share one compiled program.
    # (Zero-padding the spectrum 4x was tried: it does not remove the short-record bias.)
    step = df / (2 * harmonics)
    count = 1024 * max(2, int(np.ceil((2 * search * guess_hz / step + 1) / 1024)))
    candidates = jnp.linspace(guess_hz * (1 - search), guess_hz * (1 + search), count)
    floor_bins = 64 * int(np.ceil((harmonics * guess_hz * search + 2.0) / df / 64))
    floor_bins = min(floor_bins, (n // 2 - 1) // 2)
    return _estimate(x, df, candidates, harmonics, floor_bins, guess_hz, search)


def _power_spectrum(x):
    """The Hann-windowed power spectrum of the mean-removed record (both searches')."""
    xw = (x - jnp.mean(x)) * jnp.hanning(x.shape[0])
    return jnp.abs(jnp.fft.rfft(xw)) ** 2


@eqx.filter_jit
def _estimate_core(x, df, candidates, harmonics, floor_bins):
    power = _power_spectrum(x)
    score, u = _harmonic_sum(power, df, candidates, harmonics, floor_bins)
    # The score is piecewise constant: the centre of the best plateau around the argmax.
    first = jnp.argmax(score)
    on = score >= score[first] - 1e-9 * jnp.abs(score[first])
    i = jnp.arange(score.shape[0])
    run = jnp.cumsum(~on)  # plateau label: constant along a run of `on`
    same = on & (run == run[first])
    best = jnp.round(jnp.sum(jnp.where(same, i, 0)) / jnp.sum(same)).astype(int)
    return candidates[best], u[best], best


def _estimate(x, df, candidates, harmonics, floor_bins, guess_hz, search):
    shaft, u, best = _estimate_core(x, df, candidates, harmonics, floor_bins)
    best = int(best)
    edge = max(1, int(np.ceil(df / float(candidates[1] - candidates[0]))))  # one bin
    found = tuple(int(k) + 1 for k in np.flatnonzero(np.asarray(u) > 10.0))
    return ShaftSpeedEstimate(
        shaft_hz=float(shaft), guess_hz=float(guess_hz), search=float(search),
        harmonic_power=u, harmonics_found=found,
        at_search_edge=bool(best < edge or best >= candidates.shape[0] - edge))


# The coarse search's settings, chosen on the CWRU records' three sensors (in-sample: an
# exploration of 2026-12-24, then `_OWN` and the grid below the range after the review).
_CAP = math.log1p(100.0)  # each harmonic counts at most as much as u = 100
_FOUND = 10.0  # u above which a harmonic counts as present (~4.5e-5 per bin by chance)
_SUBMULTIPLE_TOLERANCE = 0.003  # a sub-multiple is searched within +-0.3 % of f/m
_FLOOR_HZ = 3.0  # each bin's floor: the median of +-3 Hz around it
_OWN = 3  # a sub-multiple needs its fundamental and two more of its own harmonics
_REVOLUTIONS = 20
_REFINE = 0.005  # the coarse speed is refined within +-0.5 %


def find_shaft_speed(x, fs: float, range_hz: tuple | None = None, harmonics: int = 10,
                     min_seconds: float = 8.0) -> ShaftSpeedEstimate:
    """The shaft speed of a record that states none, found without a guess (see the module
    docstring): a capped harmonic sum over `range_hz`, the fundamental required; then
    the best candidate's half (or else third) where its own harmonics, those that are not
    the candidate's, are there too (the fundamental and two more); then
    `estimate_shaft_speed` within +-0.5 % of that. (Taking sub-multiples up to three
    times, or with the fundamental and one more, was tried on the CWRU records: 1-2 more
    channels wrong.)

    **Arguments:**

    - `x`: the record (1-D; at least `min_seconds`, and 20 revolutions at the range's
      low end).
    - `fs`: its sampling rate (Hz).
    - `range_hz`: `(low, high)` in Hz; default from 5 Hz (or 20 revolutions of the
      record, if higher) to 100 Hz (or the highest speed whose `harmonics` harmonics lie
      below `fs / 2`, if lower): 300-6000 rpm.
    - `harmonics`: how many shaft harmonics are summed (default 10).
    - `min_seconds`: shorter records are refused (default 8 s: on the CWRU records'
      120 fault channels it was right on 114 at 10 s, 112 at 8 s, 99 at 5 s and 49 at
      2 s, nearly every wrong one called reliable).

    **Returns:** a `ShaftSpeedEstimate` with `range_hz` and `submultiple` set;
    `shaft_hz` is NaN where no candidate's fundamental stands out. Check `reliable`: a
    sub-multiple below the range is flagged as at its edge. It needs the shaft's own
    lines: a record without them (a simulation of this package's model, which has no
    unbalance) gives the strongest other series, e.g. BPFO, as the speed; lines of
    looseness or rub at half the speed, with two more of their own odd harmonics, halve
    it; a record whose strongest series is the mains' gives the mains frequency.

    On the CWRU records (10 s, 12 kHz, default range), on which its settings were chosen
    (in-sample), see `experiments/cwru_diagnosis.py --sections speed` and the README. A
    guess, where one is known, is safer.
    """
    x = jnp.asarray(x, dtype=float)
    if x.ndim != 1 or x.shape[0] < 2:
        raise ValueError(f"x must be 1-D with samples, got shape {x.shape}")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive number, got {fs}")
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) \
            or harmonics < 2:
        raise ValueError(f"harmonics must be an integer of at least 2, got {harmonics!r}")
    harmonics = int(harmonics)
    n = x.shape[0]
    seconds = n / fs
    if not seconds >= min_seconds:
        raise ValueError(f"the record lasts {seconds:.3g} s; a shaft speed found without a "
                         f"guess needs at least {min_seconds:g} s (shorter records lock on "
                         "other line series: give the speed)")
    top_speed = (fs / 2 - _FLOOR_HZ - 2.0) / (harmonics * (1 + _REFINE))
    need = _REVOLUTIONS / (seconds * (1 - _REFINE))  # 20 revolutions at the low end
    if range_hz is None:
        range_hz = (max(5.0, need * (1 + 1e-9)), min(100.0, top_speed))
        if range_hz[0] >= range_hz[1]:
            raise ValueError(
                f"no speed range to search: {seconds:.3g} s at {fs:g} Hz holds 20 "
                f"revolutions only above {range_hz[0] * 60:.4g} rpm, and its {harmonics} "
                f"harmonics stay below fs/2 only under {top_speed * 60:.4g} rpm")
    try:
        lo, hi = (float(v) for v in range_hz)
    except (TypeError, ValueError):
        raise ValueError(f"range_hz must be (low, high) in Hz, got {range_hz!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"range_hz must be (low, high) with 0 < low < high, got {range_hz}")
    if hi > top_speed:
        raise ValueError(f"the {harmonics} harmonics of {hi * 60:g} rpm (the range's top) "
                         f"reach above fs/2 = {fs / 2:g} Hz: lower the range")
    if lo < need:
        raise ValueError(f"the record holds {seconds * lo * (1 - _REFINE):.3g} revolutions "
                         f"at {lo * (1 - _REFINE) * 60:.4g} rpm (the range's low end, less "
                         f"the refinement's {100 * _REFINE:g} %); at least 20 are needed")
    if not bool(jnp.all(jnp.isfinite(x))):
        raise ValueError("x holds NaN or inf")
    if not float(jnp.std(x)) > 0:
        raise ValueError("x is constant: it has no spectrum to find a speed in")
    df = fs / n
    # The grid reaches a third of the range's low end (at least 3 bins), where the
    # sub-multiples of its lowest candidates lie; the best candidate is sought in range.
    step = df / (2 * harmonics)
    candidates = jnp.arange(max(lo / 3, 3 * df), hi, step)
    top_bin = int(np.ceil((harmonics * hi * (1 + _SUBMULTIPLE_TOLERANCE) + 1.0) / df))
    floor_bins = max(2, int(np.ceil(_FLOOR_HZ / df)))
    coarse, m, valid = _find_core(x, df, candidates, lo, harmonics, top_bin, floor_bins)
    coarse, m = float(coarse), int(m)
    if not bool(valid):  # no candidate's fundamental stands out: nothing to refine
        return ShaftSpeedEstimate(shaft_hz=math.nan, guess_hz=math.nan, search=_REFINE,
                                  harmonic_power=jnp.zeros(harmonics), harmonics_found=(),
                                  at_search_edge=False, range_hz=(lo, hi), submultiple=m)
    if coarse * (1 - _REFINE) * seconds < _REVOLUTIONS:  # a sub-multiple below the range
        return ShaftSpeedEstimate(shaft_hz=coarse, guess_hz=coarse, search=_REFINE,
                                  harmonic_power=jnp.zeros(harmonics), harmonics_found=(),
                                  at_search_edge=True, range_hz=(lo, hi), submultiple=m)
    fine = estimate_shaft_speed(x, fs, coarse, search=_REFINE, harmonics=harmonics)
    edge = (fine.shaft_hz < lo * (1 + _REFINE) or fine.shaft_hz > hi * (1 - _REFINE))
    return ShaftSpeedEstimate(
        shaft_hz=fine.shaft_hz, guess_hz=coarse, search=_REFINE,
        harmonic_power=fine.harmonic_power, harmonics_found=fine.harmonics_found,
        at_search_edge=edge, range_hz=(lo, hi), submultiple=m)


def _running_median(power, half):
    """The median of `power` over +-`half` bins around each bin, computed at every
    `half // 4`-th bin and interpolated linearly (the floor varies slowly; a median at
    every bin would hold `(2 half + 1)` values per bin)."""
    n = power.shape[0]
    stride = max(1, half // 4)
    centres = jnp.arange(0, n, stride)
    start = jnp.clip(centres - half, 0, max(n - (2 * half + 1), 0))
    span = min(2 * half + 1, n)
    win = jax.vmap(lambda s: jax.lax.dynamic_slice_in_dim(power, s, span))(start)
    return jnp.interp(jnp.arange(n), centres, jnp.median(win, axis=-1))


@eqx.filter_jit
def _find_core(x, df, candidates, lo, harmonics, top_bin, floor_bins):
    """`(coarse speed, the sub-multiple taken (1, 2 or 3), whether the best candidate in
    range had its fundamental)`."""
    power = _power_spectrum(x)[:top_bin]
    u = jnp.log(2.0) * power / _running_median(power, floor_bins)
    k = jnp.arange(1, harmonics + 1)
    idx = jnp.round(candidates[:, None] * k[None, :] / df).astype(int)
    uu = u[jnp.clip(idx, 0, top_bin - 1)]  # (S, K): u at each candidate's harmonics
    score = jnp.sum(jnp.minimum(jnp.log1p(uu), _CAP), axis=-1)
    score = jnp.where(uu[:, 0] > _FOUND, score, -jnp.inf)
    best = jnp.argmax(jnp.where(candidates >= lo, score, -jnp.inf))
    valid = jnp.isfinite(score[best])  # every in-range score -inf: no fundamental
    f0 = candidates[best]
    f, taken = f0, jnp.ones((), int)
    for m in (3, 2):  # the half wins where both qualify
        near = jnp.abs(candidates / (f0 / m) - 1) < _SUBMULTIPLE_TOLERANCE
        sub = jnp.argmax(jnp.where(near, score, -jnp.inf))
        own = (k % m) != 0  # harmonics of f0/m that are not harmonics of f0
        count = jnp.sum((uu[sub] > _FOUND) & own)  # the fundamental is one of them
        ok = jnp.any(near) & jnp.isfinite(score[sub]) & (count >= _OWN)
        f, taken = jnp.where(ok, candidates[sub], f), jnp.where(ok, m, taken)
    return f, taken, valid
