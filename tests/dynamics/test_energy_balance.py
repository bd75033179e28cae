"""Energy balance of the damped, turning bearing.

For the model's forces (springs, Hertz contacts, the load, dampers) the mechanical energy
E(t, y) obeys dE/dt = dE/dt|_explicit - P_dissipated along any solution: the explicit time
derivative comes from the ball angles moving under the load (the contact geometry), a
varying load and the support position that follows it. The test integrates both integrals
beside the state and checks E(T) - E(0) = int explicit - int P. A sign error between the
races, a wrong potential or a force that does not derive from it breaks this.

Contacts are hard (`Smoothing(hard=True)`), for which 2/5 kb delta_+^(5/2) is the exact
contact potential; the Hertz force is C^1, so the integrator converges.
"""

import diffrax
import jax
import jax.numpy as jnp
import pytest
from helpers import CWRU

import jaxbearing as jb


def _balance(model, operating, duration, dt):
    slip = jb.SlipTable.zeros(CWRU.n_balls)
    support, ok = jb.SupportReference.tabulate(model, operating, slip)
    assert bool(ok)
    q0, _ = jb.static_equilibrium(model, operating, 0.0, slip)
    args = (operating, slip, support)

    def energy(t, y):
        return model.mechanical_energy(t, y, operating, slip, support)

    def field(t, state, _):
        y = state[:10]
        explicit = jax.jvp(lambda s: energy(s, y), (t,), (jnp.ones_like(t),))[1]
        return jnp.concatenate([model(t, y, args), jnp.stack([explicit,
                                                              model.dissipated_power(y)])])

    # Start slightly off equilibrium so that everything rings and the dampers work.
    y0 = jnp.concatenate([q0, jnp.zeros(5)]).at[6].set(-0.05).at[8].set(0.02)
    state0 = jnp.concatenate([y0, jnp.zeros(2)])
    n = round(duration / dt)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field), diffrax.Tsit5(), 0.0, n * dt, dt, state0,
        saveat=diffrax.SaveAt(t1=True), max_steps=n + 1,
        stepsize_controller=diffrax.ConstantStepSize())
    end = sol.ys[-1]
    change = float(energy(n * dt, end[:10]) - energy(0.0, y0))
    explicit, dissipated = float(end[10]), float(end[11])
    return change, explicit, dissipated


def _model():
    return jb.BearingModel(CWRU, jb.ModelParameters.for_bearing(CWRU, slip=0.0),
                           smoothing=jb.Smoothing(hard=True))


def test_energy_balance_at_constant_speed():
    operating = jb.OperatingConditions.from_rpm(1797.0, 1000.0)
    change, explicit, dissipated = _balance(_model(), operating, 0.02, 2.5e-7)
    assert dissipated > 1e-4  # the dampers really took energy out (J)
    assert abs(explicit) > 1e-6  # and the turning balls put some in or out
    # Measured: |residual| ~1e-10 J against ~1e-3 J dissipated.
    assert change == pytest.approx(explicit - dissipated, abs=1e-6 * dissipated)


@pytest.mark.slow  # the load-ramp case below covers a speed ramp too
def test_energy_balance_under_a_speed_ramp():
    # 20 -> 40 Hz over the 20 ms at 1000 N. Measured residual 3e-16 J.
    speed = jb.PiecewiseLinear([0.0, 0.02], [20.0, 40.0], "shaft speed (Hz)")
    operating = jb.OperatingConditions(speed, jb.PiecewiseLinear(0.0, 1000.0, "load"))
    change, explicit, dissipated = _balance(_model(), operating, 0.02, 2.5e-7)
    assert dissipated > 1e-4
    assert abs(explicit) > 1e-6
    assert change == pytest.approx(explicit - dissipated, abs=1e-9 * dissipated)


def test_energy_balance_under_speed_and_load_ramps():
    # Speed 20 -> 40 Hz and load 500 -> 1500 N over the 20 ms: the load's work and the
    # moving support reference enter through the explicit derivative (-0.30 J here).
    # The support position is tabulated and interpolated linearly over load, so the
    # explicit derivative has kinks at the table's nodes and the fixed-step quadrature is
    # first order there: measured residual 1.07e-6 J at dt = 5e-7 s, 5.7e-7 J at 2.5e-7 s
    # (1.9e-6 of the load's work).
    speed = jb.PiecewiseLinear([0.0, 0.02], [20.0, 40.0], "shaft speed (Hz)")
    load = jb.PiecewiseLinear([0.0, 0.02], [500.0, 1500.0], "radial load (N)")
    operating = jb.OperatingConditions(speed, load)
    change, explicit, dissipated = _balance(_model(), operating, 0.02, 2.5e-7)
    assert dissipated > 1e-4
    assert abs(explicit) > 1e-1  # the load ramp does work: far more than the turning balls
    assert change == pytest.approx(explicit - dissipated, abs=5e-6 * abs(explicit))
