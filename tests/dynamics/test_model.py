"""Physics of the 5-DOF model against conservation laws, statics and linear theory."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from helpers import CWRU, tone_frequency

import jaxbearing as jb


def _undamped(model):
    return dataclasses.replace(
        model, params=dataclasses.replace(model.params, cs=0.0, cp=0.0, cr=0.0)
    )


def test_energy_is_conserved_without_damping_at_zero_speed(getkey):
    # Zero damping and zero speed: a conservative system. Released from rest under a
    # 1000 N load, the shaft falls onto the balls and everything rings. A sign error
    # between the forces on the two races breaks this.
    # slip = 0 so that the energy below sees the same ball positions as the simulation.
    model = _undamped(
        jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6),), slip=0.0)
    )
    operating = jb.OperatingConditions.constant(0.0, 1000.0)
    config = jb.SimulationConfig(dt_max=2.5e-7, initial="rest", save_states=True)
    sig = jb.simulate(model, operating, duration=0.05, fs=40_000.0, key=getkey(),
                      config=config)
    assert bool(sig.ok)
    slip = jb.SlipTable.zeros(CWRU.n_balls)
    support, _ = jb.SupportReference.tabulate(model, operating, slip)
    energy = jax.vmap(lambda t, y: model.mechanical_energy(t, y, operating, slip, support))(
        sig.t, sig.states
    )
    p = model.params
    elastic = 0.5 * p.kp * sig.states[:, 3] ** 2
    scale = float(jnp.max(elastic))
    drift = float(jnp.max(jnp.abs(energy - energy[0]))) / scale
    assert drift < 1e-6
    # It really moved: the shaft swings through contact.
    assert float(jnp.min(sig.states[:, 1])) < -1e-5


def test_damped_system_settles_to_the_static_equilibrium(getkey):
    model = jb.BearingModel.default(CWRU, slip=0.0)  # the root solve uses nominal angles
    operating = jb.OperatingConditions.constant(0.0, 1000.0)
    config = jb.SimulationConfig(initial="rest", save_states=True)
    sig = jb.simulate(model, operating, duration=0.1, fs=20_000.0, key=getkey(),
                      config=config)
    q_static, result = jb.static_equilibrium(model, operating)
    q_end = sig.states[-1, :5]
    err = float(jnp.linalg.norm(q_end - q_static) / jnp.linalg.norm(q_static))
    assert err < 1e-6
    # The shaft sits lower than the pedestal by the most loaded ball's Hertzian deflection
    # plus the clearance: 13.8 um at 1 kN (Stribeck: (4.37 W / (Z kb))^(2/3) + c = 14.4 um).
    gap = float(q_static[3] - q_static[1])
    assert 10e-6 < gap < 20e-6
    # The balls carry the load and the pedestal spring takes it to the ground.
    slip = jb.SlipTable.zeros(CWRU.n_balls)
    fx, fy = model.contact_forces(0.0, q_static, operating, slip)
    assert float(fy) == pytest.approx(-1000.0, rel=1e-9)
    assert float(model.params.kp * q_static[3]) == pytest.approx(-1000.0, rel=1e-9)


# No load on purpose (no contact): the warning says so.
@pytest.mark.filterwarnings("ignore::jaxbearing.ImplausibleInputWarning")
def test_linear_pedestal_resonator_modes_match_analytic_frequencies(getkey):
    # No load and a clearance far larger than the motion: no ball contact, so the pedestal
    # and resonator are a linear, undamped 2-DOF system in y and 1-DOF in x.
    model = _undamped(jb.BearingModel.default(CWRU, c=1e-3))
    operating = jb.OperatingConditions.constant(0.0, 0.0)
    y0 = jnp.zeros(10).at[2].set(1e-6).at[3].set(1e-6).at[4].set(-0.5e-6)
    config = jb.SimulationConfig(save_states=True)
    sig = jb.simulate(model, operating, duration=0.2, fs=96_000.0, key=getkey(),
                      config=config, y0=y0)
    modes = model.linear_modes_hz()
    low, high = modes["pedestal_resonator_y"]
    assert low == pytest.approx(174.0, rel=1e-3)  # the intended modes (parameter table)
    assert high == pytest.approx(15_000.0, rel=1e-3)
    yb = np.asarray(sig.states[:, 4])
    xp = np.asarray(sig.states[:, 2])
    assert tone_frequency(yb, sig.fs, 100, 1000) == pytest.approx(low, rel=5e-3)
    assert tone_frequency(yb, sig.fs, 10_000, 20_000) == pytest.approx(high, rel=5e-3)
    assert tone_frequency(xp, sig.fs, 100, 1000) == pytest.approx(modes["pedestal_x"],
                                                                   rel=5e-3)
    # Measured acceleration is yb'' = -w^2 yb for the resonator mode: consistent output.
    assert bool(jnp.all(jnp.isfinite(sig.acceleration)))


def test_contact_only_in_the_load_zone(getkey):
    model = jb.BearingModel.default(CWRU)
    operating = jb.OperatingConditions.constant(0.0, 1000.0)
    q, _ = jb.static_equilibrium(model, operating)
    delta, phi = model.ball_deflections(0.0, q, operating, jb.SlipTable.zeros(9))
    loaded = np.asarray(delta) > 0
    # Loaded balls are those in the lower half (sin(phi) < 0): the load acts in -y.
    assert loaded.any()
    assert np.all(np.sin(np.asarray(phi))[loaded] < 0)


def test_with_resonance_places_the_upper_mode_exactly():
    p = jb.ModelParameters().with_resonance(3500.0)
    model = jb.BearingModel(CWRU, p)
    low, high = model.linear_modes_hz()["pedestal_resonator_y"]
    assert high == pytest.approx(3500.0, rel=1e-9)
    assert float(p.cr) == pytest.approx(0.1 * np.sqrt(float(p.kr) * float(p.mr)), rel=1e-12)
    with pytest.raises(ValueError, match="below the pedestal mode"):
        jb.ModelParameters().with_resonance(50.0)


def test_static_equilibrium_converges_for_every_slip_draw(getkey):
    # Regression: residuals in newtons had a rounding floor (kr q ~ 4e4 N, so ~1e-11 N)
    # above the solver's atol, and Newton reported max_steps at an exact root for about
    # half of the slip draws. Residuals are now in microns of displacement.
    model = jb.BearingModel.default(CWRU)
    operating = jb.OperatingConditions.from_rpm(1797.0)

    def solve(key):
        slip = jb.SlipTable.draw(CWRU.n_balls, key=key)
        q, result = jb.static_equilibrium(model, operating, 0.0, slip, throw=False)
        fx, fy = model.contact_forces(0.0, q, operating, slip)
        return result == optx.RESULTS.successful, fy

    ok, balance = jax.vmap(solve)(jax.random.split(getkey(), 32))
    assert bool(jnp.all(ok))
    assert np.allclose(np.asarray(balance), -1000.0, rtol=1e-9)
