"""The population sampler's share move (`share_update`, Metropolis-within-Gibbs): it
must leave each unit's conditional density of its propagation share invariant, and
cross between two distant modes of the onset that a continuous move does not cross.
The reference is quadrature of the model's own log density, evaluated through
NumPyro's log density of `population_model` (its sites, not the update's own sum)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpyro.infer.util import log_density

import jaxbearing as jb
from jaxbearing.prognosis._population import SHARE_LOGIT_RANGE, flat_data, share_update


LIFE = 10_000.0
T = np.arange(100.0, LIFE + 1.0, 100.0)
# Unit 0: flat until 9000 s, then a rise to 1.2 at failure, seen from 8000 s on; a tight
# population prior puts the onset near 3000 s instead. The two pull against each other
# and, at this noise, split the mass between onsets near 3400 s and near 8900 s, apart
# by a valley (1e-5 of the mass between 5000 and 7500 s) that small steps seldom cross.
# Unit 1 (life 6000 s, a rise from 4500 s seen throughout; padded to unit 0's length)
# has one mode: two units of different lives catch a unit index mixed up.
Y = np.where(T < 9000.0, 0.0, 1.2 * (T - 9000.0) / 1000.0)
T1 = np.arange(100.0, 6001.0, 100.0)
Y1 = np.where(T1 < 4500.0, 0.0, 1.2 * (T1 - 4500.0) / 1500.0)
PAD = T.size - T1.size
HMC_SITES = {"mu_onset": np.log(3000.0), "sd_onset": 0.1, "mu_duration": np.log(7000.0),
             "sd_duration": 0.1, "sd_condition": 0.5, "condition_offset": np.zeros((1, 2)),
             "mu_rise": np.log(1.2), "sd_rise": 0.1, "mu_noise": np.log(0.0375),
             "sd_noise": 0.1, "log_kappa": -3.0, "eps": np.zeros((2, 3)), "beta": np.zeros(2)}
DATA = (np.stack([T, np.pad(T1, (0, PAD), mode="edge")]), np.stack([Y, np.pad(Y1, (0, PAD))]),
        np.stack([T >= 8000.0, np.arange(T.size) < T1.size]), np.array([LIFE, 6000.0]),
        np.zeros(2, int))
OTHER = 0.5  # the other unit's share while one unit's conditional is computed


def _log_density(unit, shares):
    """The population density at one unit's shares (every other value fixed): NumPyro's
    log density of `population_model`, so the reference goes through the model's sites
    (its life-split factor and observations), not through the update's own sum."""
    def one(share):
        pair = jnp.full(2, OTHER).at[unit].set(share)
        return log_density(jb.prognosis.population_model, DATA + (1,),
                           {"propagation": jb.Propagation(), "smoothing": 50.0,
                            "median_life": LIFE}, {**HMC_SITES, "share": pair})[0]

    return np.asarray(jax.jit(jax.vmap(one))(jnp.asarray(shares)))


def _reference(unit):
    """A unit's conditional of its onset by quadrature in logit f (Jacobian included)."""
    v = np.linspace(-SHARE_LOGIT_RANGE, SHARE_LOGIT_RANGE, 4001)
    f = 1.0 / (1.0 + np.exp(-v))
    log_q = _log_density(unit, f) + np.log(f) + np.log1p(-f)
    p = np.exp(log_q - log_q.max())
    p /= p.sum()
    return DATA[3][unit] * (1.0 - f), p


@pytest.fixture(scope="module")
def reference():
    return _reference(0)


def _chain(key, start, steps):
    """Onset draws `(steps, units)` of repeated updates from shares `start`."""
    update = jax.jit(lambda k, f: share_update(
        k, {"share": f}, HMC_SITES, data=tuple(jnp.asarray(a) for a in flat_data(*DATA)),
        cells=512, shapes=(jb.Propagation(),), smoothing=50.0)["share"])

    def step(f, k):
        f = update(k, f)
        return f, f

    _, shares = jax.lax.scan(step, jnp.asarray(start), jax.random.split(key, steps))
    return DATA[3] * (1.0 - np.asarray(shares))


def test_the_setup_has_two_separated_modes(reference):
    onset, p = reference
    early = p[onset < 6000.0].sum()
    assert 0.25 < early < 0.75  # both modes carry mass
    valley = p[(onset > 5000.0) & (onset < 7500.0)].sum()
    assert valley < 1e-4  # 1e-5: a continuous move starting in one mode stays there


def test_the_share_move_samples_both_modes_in_their_proportions(getkey, reference):
    onset, p = reference
    early = p[onset < 6000.0].sum()
    mean = float(np.sum(p * onset))
    late_mean = np.sum((p * onset)[onset > 6000.0]) / p[onset > 6000.0].sum()
    onset1, p1 = _reference(1)
    mean1, sd1 = float(np.sum(p1 * onset1)), float(np.sqrt(np.sum(p1 * onset1**2)
                                                          - np.sum(p1 * onset1) ** 2))
    for start in (0.05, 0.7):  # unit 0 in the late mode, in the early one
        draws = _chain(getkey(), [start, OTHER], 4000)[200:]
        d0 = draws[:, 0]
        # 3800 nearly independent draws; tolerances about 4 standard errors: the early
        # mass ~0.5 (s.e. 0.008), the mean (s.e. ~45 s), the late mode's mean (sd 68 s
        # over ~1900 draws: s.e. ~1.6 s, doubled for autocorrelation)
        assert np.mean(d0 < 6000.0) == pytest.approx(early, abs=0.035)
        assert np.mean(d0) == pytest.approx(mean, abs=180.0)
        assert np.mean(d0[d0 > 6000.0]) == pytest.approx(late_mean, abs=8.0)
        # the other unit, updated in the same step, samples its own conditional
        assert np.mean(draws[:, 1]) == pytest.approx(mean1, abs=4 * sd1 / np.sqrt(1900))
        assert np.std(draws[:, 1]) == pytest.approx(sd1, rel=0.1)


def test_a_share_outside_the_covered_range_moves_into_it(getkey):
    start = 1e-7  # logit -16: outside the proposal's [-12, 12]
    draws = _chain(getkey(), [start, OTHER], 5)[:, 0]
    assert np.all(draws < LIFE * (1 - 1 / (1 + np.exp(SHARE_LOGIT_RANGE))))


def test_fit_population_refuses_bad_sampler_settings(getkey):
    t = np.arange(100.0, 2001.0, 100.0)
    h = np.exp(np.where(t < 1500.0, 0.0, (t - 1500.0) / 500.0))
    for bad in (1, 16, 2.5, True):
        with pytest.raises(ValueError, match="share_cells must be an integer >= 32 or None"):
            jb.fit_population([t, t], [h, h], [0, 0], key=getkey(), share_cells=bad)
    with pytest.raises(ValueError, match="init must be one of"):
        jb.fit_population([t, t], [h, h], [0, 0], key=getkey(), init="zero")
