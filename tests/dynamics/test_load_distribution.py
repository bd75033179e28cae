"""The bearing carries the load the user names, distributed as rolling-bearing theory says.

Theory (method.md section 10; Harris & Kotzalas, Stribeck), computed here independently of
the model: with radial clearance c and shaft displacement delta_r towards the load, ball
deflection delta_r cos(psi) - c, epsilon = (1 - c/delta_r)/2,
F_r = Z Q_max J_r(epsilon), J_r by quadrature, Q_max = kb (delta_r - c)^1.5.
"""

import jax
import numpy as np
import pytest
from scipy import integrate, optimize

import jaxbearing as jb


LOADS = [100.0, 1000.0, 10_000.0]


def j_r(epsilon: float) -> float:
    """Harris's radial load integral for a continuous ring of balls."""
    if epsilon >= 0.5:  # zero clearance or preload: the integral over the loaded half
        limit = np.pi if epsilon > 0.5 else np.pi / 2
    else:
        limit = np.arccos(1 - 2 * epsilon)

    def integrand(psi):
        base = max(1 - (1 - np.cos(psi)) / (2 * epsilon), 0.0)
        return base**1.5 * np.cos(psi)

    return integrate.quad(integrand, -limit, limit, limit=200)[0] / (2 * np.pi)


def theory(load, n_balls, kb, clearance):
    """(delta_r, Q_max, half-angle of the loaded zone) of the continuous-ring theory."""

    def balance(delta_r):
        eps = 0.5 * (1 - clearance / delta_r)
        return n_balls * kb * (delta_r - clearance) ** 1.5 * j_r(eps) - load

    delta_r = optimize.brentq(balance, clearance * (1 + 1e-9), clearance + 1e-3, xtol=1e-15)
    q_max = kb * (delta_r - clearance) ** 1.5
    return delta_r, q_max, np.arccos(clearance / delta_r)


def _static(model, load):
    operating = jb.OperatingConditions.constant(0.0, load)
    q, result = jb.static_equilibrium(model, operating)
    slip = jb.SlipTable.zeros(model.geometry.n_balls)
    delta, phi = model.ball_deflections(0.0, q, operating, slip)
    forces = np.asarray(model.params.kb) * np.maximum(np.asarray(delta), 0.0) ** 1.5
    fx, fy = model.contact_forces(0.0, q, operating, slip)
    return q, forces, np.asarray(phi), float(fx), float(fy)


def test_stribeck_zero_clearance():
    # Zero clearance: J_r = 0.2288, Q_max = 4.37 F_r / Z for a continuous ring. Nine
    # discrete balls, one at the bottom (phase 3 pi / 2): within 2 % of it.
    assert j_r(0.5) == pytest.approx(0.2288, abs=2e-4)
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry, c=0.0),
                            phase=1.5 * np.pi)
    _, forces, _, _, fy = _static(model, 1000.0)
    assert fy == pytest.approx(-1000.0, rel=1e-9)
    stribeck = 1000.0 / (geometry.n_balls * 0.2288)
    assert forces.max() == pytest.approx(stribeck, rel=0.02)


@pytest.mark.parametrize("name", sorted(jb.BEARINGS))
@pytest.mark.parametrize("load", LOADS)
def test_balls_carry_the_named_load(name, load):
    geometry = jb.get_bearing(name)
    model = jb.BearingModel.default(geometry)
    q, forces, phi, fx, fy = _static(model, load)
    # The acceptance: the balls carry the named load within 1 % (it is exact here).
    assert -fy == pytest.approx(load, rel=1e-9)
    assert abs(fx) < 1e-9 * load
    # ... and the shaft support none of it; the pedestal spring takes it to the ground.
    kp = float(model.params.kp)
    assert float(q[3]) == pytest.approx(-load / kp, rel=1e-12)
    # The state is a rest point of the vector field itself (not only of the statics):
    # every acceleration vanishes, to 1e-9 of the load over the shaft's mass.
    operating = jb.OperatingConditions.constant(0.0, load)
    slip = jb.SlipTable.zeros(geometry.n_balls)
    support, ok = jb.SupportReference.tabulate(model, operating, slip)
    assert bool(ok)
    rate = np.asarray(model(0.0, jax.numpy.concatenate([q, jax.numpy.zeros(5)]),
                            (operating, slip, support)))
    assert np.max(np.abs(rate[5:])) < 1e-9 * load / float(model.params.ms)
    # Against the continuous-ring theory: Q_max, the shaft displacement and the loaded zone.
    c, kb = float(model.params.c), float(model.params.kb)
    delta_r, q_max, psi_l = theory(load, geometry.n_balls, kb, c)
    # Discrete balls at one cage angle differ from a continuous ring by a few per cent
    # (8-13 balls); 6 % bounds every preset and load here.
    assert forces.max() == pytest.approx(q_max, rel=0.06)
    assert float(q[3] - q[1]) == pytest.approx(delta_r, rel=0.04)
    # The most loaded ball deflects (Q_max / kb)^(2/3), Hertz.
    assert (forces.max() / kb) ** (2 / 3) == pytest.approx((q_max / kb) ** (2 / 3), rel=0.04)
    # Loaded balls lie inside the loaded zone |psi| < psi_l about the load line (-y).
    psi = np.abs(np.mod(phi - 1.5 * np.pi + np.pi, 2 * np.pi) - np.pi)
    loaded = forces > 1e-6 * forces.max()
    assert loaded.sum() >= 1
    assert np.all(psi[loaded] < psi_l * 1.05)
    outside = psi > psi_l * 1.05
    assert np.all(forces[outside] < 1e-3 * forces.max())


def test_theory_helper_is_right():
    # The loaded zone of a ring whose delta_r = 2c spans 120 deg (cos psi_l = 1/2) and
    # epsilon = 1/4.
    eps = 0.25
    psi_l = np.arccos(1 - 2 * eps)
    assert psi_l == pytest.approx(np.pi / 3)
    # Harris & Kotzalas's table of J_r for point contact (4 decimals).
    table = {0.1: 0.1156, 0.2: 0.1590, 0.3: 0.1892, 0.4: 0.2117, 0.5: 0.2288}
    for epsilon, value in table.items():
        assert j_r(epsilon) == pytest.approx(value, abs=1e-4)


def test_load_ramp_passes_through_the_balls(getkey):
    # A slow load ramp 500 -> 2000 N (quasi-static against the loaded bearing's lowest
    # mode, ~700 Hz): at every instant the balls carry W(t); only the dynamic part (the
    # varying compliance as balls move, the ramp's inertia) goes elsewhere. Before the fix
    # they carried ~3 %.
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, slip=0.0)
    load = jb.PiecewiseLinear([0.0, 0.15], [500.0, 2000.0], "radial load (N)")
    speed = jb.PiecewiseLinear(0.0, 1797 / 60, "shaft speed (Hz)")
    operating = jb.OperatingConditions(speed, load)
    config = jb.SimulationConfig(save_states=True)
    sig = jb.simulate(model, operating, duration=0.2, fs=10_000.0, key=getkey(),
                      config=config)
    assert bool(sig.ok)
    slip = jb.SlipTable.zeros(geometry.n_balls)
    fy = jax.vmap(lambda t, y: model.contact_forces(t, y[:5], operating, slip)[1])(
        sig.t, sig.states)
    w = jax.vmap(operating.load_n)(sig.t)
    ratio = -np.asarray(fy) / np.asarray(w)
    # Measured (10 kHz samples): within 5 % in the first 20 ms (the ramp starts abruptly at
    # t = 0), within 2 % along the rest of the ramp (the dampers' share of a steadily
    # moving pedestal, (cs + cp) dW/dt / kp ~ 1 %), and back to 1 once the load holds.
    assert np.all(np.abs(ratio[20:1500] - 1) < 0.05)
    assert np.all(np.abs(ratio[200:1500] - 1) < 0.02)
    assert np.all(np.abs(ratio[1800:] - 1) < 1e-3)


def test_fast_load_change_is_not_amplified(getkey):
    # A 100 N step in 0.1 ms at 1 kN. The support point follows the load averaged over
    # 10 ms, so the step is shared with the support at first and passes to the balls over
    # the window. (Had the support point followed W(t) itself, it would have driven the
    # shaft with (1 + ks/kp) ~ 31 times the step: measured 3.3 kN peaks.) Measured: the
    # ball load stays within 1030-1120 N and settles at 1100 N.
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, slip=0.0)
    load = jb.PiecewiseLinear([0.02, 0.0201], [1000.0, 1100.0], "radial load (N)")
    operating = jb.OperatingConditions(jb.PiecewiseLinear(0.0, 29.95, "speed"), load)
    sig = jb.simulate(model, operating, duration=0.06, fs=20_000.0, key=getkey(),
                      config=jb.SimulationConfig(save_states=True))
    slip = jb.SlipTable.zeros(geometry.n_balls)
    fy = -np.asarray(jax.vmap(lambda t, y: model.contact_forces(t, y[:5], operating,
                                                                slip)[1])(sig.t, sig.states))
    after = np.asarray(sig.t) > 0.02
    assert fy[after].max() < 1150.0 and fy[after].min() > 1000.0
    assert np.mean(fy[-20:]) == pytest.approx(1100.0, abs=1.0)


def test_equilibrium_converges_across_the_search_ranges():
    # Regression: Newton on the force balance diverged for ~5 % of random draws (light load,
    # large clearance: a single ball touches and the Jacobian has rank one). Draws over the
    # identification ranges of kb and c, loads 10 N-20 kN, random cage phase and slip, with
    # an outer-race spall in the load zone.
    import dataclasses

    import optimistix as optx

    rng = np.random.default_rng(0)
    n = 200
    geometry = jb.get_bearing("cwru-6205-de")
    base = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 2e-5),))
    kb = 10 ** rng.uniform(9, 12, n)
    c = 10 ** rng.uniform(-7, -5, n)
    load = 10 ** rng.uniform(1, 4.3, n)
    phase = rng.uniform(0, 2 * np.pi, n)

    @jax.jit
    @jax.vmap
    def solve(kb, c, load, phase, key):
        params = dataclasses.replace(base.params, kb=kb, c=c)
        model = dataclasses.replace(base, params=params, phase=phase)
        operating = jb.OperatingConditions.from_rpm(1797.0, load)
        slip = jb.SlipTable.draw(geometry.n_balls, key=key)
        q, result = jb.static_equilibrium(model, operating, 0.0, slip, throw=False)
        return result == optx.RESULTS.successful, model.contact_forces(
            0.0, q, operating, slip)[1]

    ok, fy = solve(kb, c, load, phase, jax.random.split(jax.random.key(1), n))
    assert bool(np.all(np.asarray(ok)))
    np.testing.assert_allclose(-np.asarray(fy), load, rtol=1e-9)
