"""`simulate`: integrate the 5-DOF model with diffrax and sample the accelerometer."""

import dataclasses
import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import jax.tree_util as jtu
import numpy as np

from .._checks import check_band, check_finite, check_key, check_nonnegative, is_concrete
from .._custom_types import Key
from ._antialias import decimate
from ._model import BearingModel
from ._operating import OperatingConditions
from ._plausible import warn_implausible
from ._signal import RESULTS, Signal
from ._slip import SlipTable
from ._solver import UnrolledTsit5
from ._support import WINDOW as SUPPORT_WINDOW, SupportReference


class SimulationConfig(eqx.Module):
    """How to integrate (hashable: every field is static).

    - `dt_max`: the largest integration step in s (default 1 us). The step actually used is
      `1 / (fs * q)` with the smallest integer oversampling factor `q` that keeps it under
      `dt_max`; `q` is also the decimation factor of the anti-alias filter.
    - `solver`: a diffrax explicit solver (default `UnrolledTsit5`: diffrax's `Tsit5`,
      5th order, with the stages of a step unrolled, 1.3x faster batched on XLA:CPU; on a
      fixed grid: predictable cost and identical step counts across a vmapped batch,
      diffrax #692). `diffrax.Tsit5()` gives the same steps to rounding.
    - `initial`: `"static"` (start at the static equilibrium under the load at t = 0, no
      start-up transient) or `"rest"` (released from rest with the balls just touching
      and unloaded: the shaft at its support point, the pedestal and resonator one
      clearance above it; the shaft then falls onto the balls).
    - `save_states`: also return the 10 states at the sample times.
    - `progress_meter`: a diffrax progress meter over the integration steps (default
      none; `diffrax.TqdmProgressMeter(refresh_steps=...)` draws a bar, as `jaxbearing
      simulate` does on a terminal). Compilation, before the first step, is not shown.
    - `adjoint`: how diffrax differentiates the solve. The default,
      `RecursiveCheckpointAdjoint`, serves reverse mode (`jax.grad`) in bounded memory;
      `diffrax.ForwardMode()` serves forward mode (`jax.jvp`, `jax.jacfwd`), which is the
      cheap way to a Jacobian with few inputs and many outputs (`identification`'s Fisher
      information). Reverse mode does not run through `ForwardMode`, nor forward mode
      through the default.
    """

    dt_max: float = eqx.field(static=True, default=1e-6)
    solver: diffrax.AbstractSolver = eqx.field(static=True, default=UnrolledTsit5())
    initial: str = eqx.field(static=True, default="static")
    save_states: bool = eqx.field(static=True, default=False)
    adjoint: diffrax.AbstractAdjoint = eqx.field(
        static=True, default=diffrax.RecursiveCheckpointAdjoint())
    progress_meter: diffrax.AbstractProgressMeter = eqx.field(
        static=True, default=diffrax.NoProgressMeter())

    def __check_init__(self):
        if not self.dt_max > 0:
            raise ValueError(f"dt_max must be > 0, got {self.dt_max!r}")
        if self.initial not in ("static", "rest"):
            raise ValueError(f"initial must be 'static' or 'rest', got {self.initial!r}")


_STEP_FIELDS = ("kr", "mr", "mp", "ms", "ks", "kp", "kb")


def _highest_mode_rad_s(model: BearingModel, xp=jnp):
    """Rough highest natural angular frequency (rad/s): the resonator on the pedestal, the
    shaft on its support and the contacts, the pedestal on its springs and the contacts,
    and the shaft against the pedestal, with all balls loaded to a generous 50 um (an
    upper bound for the search ranges' contacts). `xp = np` for concrete parameters,
    `jnp` (per batch member) for traced ones."""
    p = model.params
    if xp is np:
        p = dataclasses.replace(p, **{k: np.asarray(getattr(p, k)) for k in _STEP_FIELDS})
    k_contact = 1.5 * p.kb * np.sqrt(50e-6) * model.geometry.n_balls
    w2 = xp.stack(xp.broadcast_arrays(
        p.kr / p.mr * (1 + p.mr / p.mp),
        (p.ks + k_contact) / p.ms,
        (p.kp + p.kr + k_contact) / p.mp,
        k_contact * (1 / p.ms + 1 / p.mp),
    ))
    return xp.sqrt(xp.max(w2, axis=0))


STABLE_STEP = 0.8  # largest omega * dt accepted (Tsit5 is stable to ~3 on the imaginary axis)
RUNAWAY_M = 0.1  # a displacement beyond this is no bearing motion
MAX_STEPS = 1e8  # integration steps of one simulation (their record: 0.8 GB of float64)


def substeps(fs: float, dt_max: float) -> int:
    """Integration steps per output sample: the fewest that keep the step <= `dt_max`
    (at least one: at a rate above 1 / `dt_max` the step is the sample interval)."""
    return max(1, math.ceil(1.0 / (fs * dt_max) - 1e-9))


def check_inputs(model, operating, duration, fs, config, band=None) -> None:
    """`simulate`'s checks of concrete inputs (a `ValueError` naming the problem)."""
    if not isinstance(model, BearingModel):
        raise ValueError(f"model must be a BearingModel, got {type(model).__name__}")
    if not isinstance(operating, OperatingConditions):
        raise ValueError(
            f"operating must be OperatingConditions, got {type(operating).__name__}"
        )
    for name, value in (("duration", duration), ("fs", fs)):
        if not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    if round(duration * fs) < 16:
        raise ValueError(f"duration * fs = {duration * fs:g} samples; need at least 16")
    steps = round(duration * fs) * substeps(fs, config.dt_max)
    if steps > MAX_STEPS:
        raise ValueError(
            f"{duration:g} s at {fs:g} Hz with a step of at most {config.dt_max:g} s is "
            f"{steps:.3g} integration steps, each recorded before decimation "
            f"({8 * steps / 2**30:.3g} GiB); the limit is {MAX_STEPS:.0e} (simulate "
            "shorter pieces, a lower fs or a larger SimulationConfig.dt_max)")
    if band is not None:
        lo, hi = check_band("band", band)
        if hi > fs / 2:
            raise ValueError(
                f"sampling rate fs = {fs:g} Hz is too low for the requested band up to "
                f"{hi:g} Hz (Nyquist {fs / 2:g} Hz): use fs >= {2 * hi:g} Hz"
            )
    p = model.params
    if all(is_concrete(getattr(p, k)) for k in _STEP_FIELDS):
        w_max = float(np.max(_highest_mode_rad_s(model, np)))
        dt = 1.0 / (fs * substeps(fs, config.dt_max))
        if w_max * dt > STABLE_STEP:
            raise ValueError(
                f"integration step {dt:.3g} s is too coarse for the model's highest mode "
                f"(~{w_max / (2 * math.pi):.3g} Hz): lower SimulationConfig.dt_max below "
                f"{STABLE_STEP / w_max:.3g} s"
            )
    for fault in model.faults:
        if getattr(fault, "ball", 0) >= model.geometry.n_balls:
            raise ValueError(
                f"BallFault.ball = {fault.ball} but the bearing has "
                f"{model.geometry.n_balls} balls"
            )


def simulate(
    model: BearingModel,
    operating: OperatingConditions,
    *,
    duration: float,
    fs: float,
    key: Key,
    config: SimulationConfig = SimulationConfig(),
    noise_std=0.0,
    band: tuple[float, float] | None = None,
    y0=None,
) -> Signal:
    """Simulate the accelerometer signal of `model` under `operating` conditions.

    Integrates the 10 first-order states with `config.solver` on a fixed grid of step
    `1 / (fs q)`, records the resonator acceleration at every step, low-passes it and
    decimates by `q` (no frequency above Nyquist folds into the band), adds Gaussian sensor
    noise of standard deviation `noise_std` (m/s^2).

    **Arguments:**

    - `model`: a `BearingModel` (its array fields may carry a batch axis under `jax.vmap`).
    - `operating`: `OperatingConditions` (speed in Hz and load in N, functions of time).
    - `duration`: simulated time in s (static).
    - `fs`: output sampling rate in Hz (static).
    - `key`: PRNG key for the ball slip and the sensor noise.
    - `config`: `SimulationConfig`.
    - `noise_std`: sensor-noise standard deviation in m/s^2.
    - `band`: optional (lo, hi) Hz band the caller will analyse; `fs` must cover it.
    - `y0`: optional initial state, shape `(10,)` (m, m/s); overrides `config.initial`.

    **Returns:** a `Signal`. Failures are reported per batch member in `Signal.result`
    (`RESULTS`: NaN parameters, a step too coarse for the member's stiffest mode, a failed
    initial equilibrium, NaN/inf or runaway states) and `Signal.ok` is then False; they
    are never raised from inside a batch, and one member's failure leaves the others
    untouched. Compiled once per shape; vmappable and differentiable
    with respect to every array field of `model` and `operating`.
    """
    if not jax.config.jax_enable_x64:
        raise ValueError(
            "jaxbearing needs float64 (micron deflections, energy and gradient accuracy): "
            "call jax.config.update('jax_enable_x64', True) at start-up"
        )
    check_inputs(model, operating, duration, fs, config, band)
    check_key("key", key)
    check_nonnegative("noise_std", noise_std)
    warn_implausible(model, operating, fs, noise_std, states_only=config.save_states)
    if y0 is not None:
        y0 = jnp.asarray(y0, dtype=float)
        if y0.shape != (10,):
            raise ValueError(f"y0 must have shape (10,), got {y0.shape}")
        check_finite("y0", y0)
    q = substeps(fs, config.dt_max)
    n_out = int(round(duration * fs))
    model, operating = as_float_arrays((model, operating))
    noise_std = jnp.asarray(noise_std, dtype=float)
    return _simulate(model, operating, key, noise_std, y0, n_out, q, float(fs), config)


def as_float_arrays(tree):
    """Every Python number in `tree` as a float64 array, so that `filter_jit` traces it
    instead of treating it as static (one compilation for all values)."""

    def convert(leaf):
        if isinstance(leaf, bool):
            return leaf
        if isinstance(leaf, int | float | np.floating | np.integer):
            return jnp.asarray(leaf, dtype=float)
        return leaf

    return jtu.tree_map(convert, tree)


def _all_finite(tree):
    leaves = jtu.tree_leaves(eqx.filter(tree, eqx.is_inexact_array))
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves]))


@eqx.filter_jit
def _simulate(model, operating, key, noise_std, y0, n_out, q, fs, config) -> Signal:
    params_ok = _all_finite((model, operating)) & jnp.isfinite(noise_std) & (noise_std >= 0)
    slip_key, noise_key = jax.random.split(key)
    slip = SlipTable.draw(model.geometry.n_balls, key=slip_key)
    dt = 1.0 / (fs * q)
    n_steps = n_out * q
    t1 = n_steps * dt
    support, eq_ok = SupportReference.tabulate(model, operating, slip)
    if y0 is None and config.initial == "static":
        # The static equilibrium at t = 0 is where the support is unloaded: the balls
        # carry W(0) and the pedestal sits at -W(0)/kp (`static_equilibrium`, without a
        # second solve).
        load0 = operating.load_n.average(0.0, SUPPORT_WINDOW)
        xs0, ys0 = support.position(load0)
        yp0 = -load0 / model.params.kp
        y0 = jnp.concatenate([jnp.stack([xs0, ys0, jnp.zeros_like(yp0), yp0, yp0]),
                              jnp.zeros(5)])
    elif y0 is None:
        # Released from rest: the shaft at its support point, the pedestal and resonator a
        # clearance above it, so the balls just touch and carry nothing; the shaft then
        # falls onto them under the load.
        xs0, ys0 = support.at(operating, 0.0)
        lift = ys0 + model.params.c
        y0 = jnp.concatenate([jnp.stack([xs0, ys0, xs0, lift, lift]), jnp.zeros(5)])
    t_out = jnp.arange(n_out) * (1.0 / fs)

    def accelerometer(t, y, args):
        return model.resonator_acceleration(y), jnp.max(jnp.abs(y[:5]))

    subs = [diffrax.SubSaveAt(t0=True, steps=True, fn=accelerometer)]
    if config.save_states:
        subs.append(diffrax.SubSaveAt(ts=t_out))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(model.vector_field(operating, slip, support)),
        config.solver,
        t0=0.0,
        t1=t1,
        dt0=None,
        y0=y0,
        saveat=diffrax.SaveAt(subs=subs),
        stepsize_controller=diffrax.StepTo(ts=jnp.linspace(0.0, t1, n_steps + 1)),
        max_steps=n_steps,
        adjoint=config.adjoint,
        progress_meter=config.progress_meter,
        throw=False,
    )
    fine, displacement = sol.ys[0]
    accel = decimate(fine[:n_steps], q)[:n_out]
    accel = accel + noise_std * jax.random.normal(noise_key, accel.shape)
    states = sol.ys[1] if config.save_states else None
    # Lowest priority first: a later, more specific cause overrides an earlier one.
    result = RESULTS.promote(sol.result)
    result = RESULTS.where(jnp.max(displacement) > RUNAWAY_M, RESULTS.runaway, result)
    finite = jnp.all(jnp.isfinite(fine)) & jnp.all(jnp.isfinite(displacement))
    result = RESULTS.where(finite, result, RESULTS.nonfinite_state)
    result = RESULTS.where(eq_ok, result, RESULTS.equilibrium_failed)
    step_ok = _highest_mode_rad_s(model) * dt <= STABLE_STEP
    result = RESULTS.where(step_ok, result, RESULTS.step_too_coarse)
    result = RESULTS.where(params_ok, result, RESULTS.invalid_parameters)
    return Signal(t_out, accel, fs, dt, states, result, eq_ok)
