"""`simulate`: integrate the 5-DOF model with diffrax and sample the accelerometer;
`simulate_batch`: the same for a batch, integrated as one ODE with a column per member
(optionally spread over the devices of a mesh)."""

import dataclasses
import math
import warnings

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
from ._operating import OperatingConditions, PiecewiseLinear
from ._plausible import warn_implausible
from ._signal import RESULTS, Signal
from ._slip import SlipTable
from ._solver import UnrolledTsit5
from ._support import WINDOW as SUPPORT_WINDOW, SupportReference
from ._vector_field import from_deviations, resonator_acceleration, to_deviations


def _dtype_name(dtype) -> str:
    """'float32' for "float32", np.float32, jnp.float32 or np.dtype("float32"); anything
    else as given, for `SimulationConfig`'s check to name."""
    try:
        return np.dtype(dtype).name
    except TypeError:
        return dtype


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
    - `stepsize_controller`: `None` (default: the fixed grid of step `1 / (fs q)`) or a
      diffrax adaptive controller, e.g. `diffrax.PIDController(rtol=1e-6, atol=1e-12)`
      (`atol` applies to metres and m/s alike; `1e-6 rtol` is what BENCHMARKS.md
      measured): the solver then chooses its steps (at most `max_steps` times as many as
      the grid has) and the accelerometer is read on the grid `1 / (fs q)` from the
      solver's dense output, then decimated as on the fixed grid; `dt_max` then sets that
      grid only (e.g. `8e-6`: q = 3 at 48 kHz), and the fixed grid's stability check does
      not apply. `benchmarks/work_precision.py` compares the two (BENCHMARKS.md). In
      `simulate_batch` the batch is one ODE with one step for all members: the
      controller's error norm is taken per member and the worst finite member sets the
      step (a member that goes non-finite mid-run still rejects every step, and the whole
      batch then ends `max_steps_reached`: use `vmap(simulate)` where members must stay
      independent).
    - `max_steps`: the adaptive controller's step budget, as a multiple of the grid's
      steps (default 16: at `dt_max = 8e-6` and 48 kHz, 48 steps per output sample; a
      run that needs more ends with `RESULTS.max_steps_reached`). Unused on the fixed
      grid.
    - `progress_meter`: a diffrax progress meter over the integration steps (default
      none; `diffrax.TqdmProgressMeter(refresh_steps=...)` draws a bar, as `jaxbearing
      simulate` does on a terminal). Compilation, before the first step, is not shown.
    - `adjoint`: how diffrax differentiates the solve. The default,
      `RecursiveCheckpointAdjoint`, serves reverse mode (`jax.grad`) in bounded memory;
      `diffrax.ForwardMode()` serves forward mode (`jax.jvp`, `jax.jacfwd`), which is the
      cheap way to a Jacobian with few inputs and many outputs (`identification`'s Fisher
      information). Reverse mode does not run through `ForwardMode`, nor forward mode
      through the default.
    - `dtype`: `"float64"` (default) or `"float32"`, the precision of the integration.
      The set-up (slip table, statics, initial state) is float64 either way, so the two
      draw the same slip from the same key. In float32 the states (displacements from
      an origin, the state at the start of each piece of about 4096 steps; the
      resonator relative to the pedestal: `to_deviations`), the solver's time (counted
      in steps within a piece) and the vector field's per-ball arithmetic are float32;
      the kinematics (angles, load, support point) are computed in float64 from the
      time and cast per member (`VectorField.astype`); the record is decimated and
      returned in float64. On a CPU core 1.5-1.6x float64's throughput at batch 64-256
      (no faster at batch 1). Its error against float64, measured in BENCHMARKS.md, is
      far below a record's sensor noise but not rounding: use float64 for physics
      checks and gradients (identification keeps float64). The fixed grid only (an
      adaptive controller is refused); no progress meter.
    """

    dt_max: float = eqx.field(static=True, default=1e-6)
    solver: diffrax.AbstractSolver = eqx.field(static=True, default=UnrolledTsit5())
    initial: str = eqx.field(static=True, default="static")
    save_states: bool = eqx.field(static=True, default=False)
    adjoint: diffrax.AbstractAdjoint = eqx.field(
        static=True, default=diffrax.RecursiveCheckpointAdjoint())
    progress_meter: diffrax.AbstractProgressMeter = eqx.field(
        static=True, default=diffrax.NoProgressMeter())
    stepsize_controller: diffrax.AbstractAdaptiveStepSizeController | None = eqx.field(
        static=True, default=None)
    max_steps: float = eqx.field(static=True, default=16.0)
    dtype: str = eqx.field(static=True, default="float64", converter=_dtype_name)

    def __check_init__(self):
        if self.dtype not in ("float64", "float32"):
            raise ValueError(f"dtype must be 'float64' or 'float32', got {self.dtype!r}")
        if self.dtype == "float32" and self.stepsize_controller is not None:
            raise ValueError(
                "dtype='float32' runs on the fixed grid only: an adaptive controller's "
                "error estimate meets float32's rounding (rtol 1e-5 and 1e-6 ran out of "
                "steps in a 5 ms run); use the fixed grid (e.g. dt_max=8e-6: 0.16 % in "
                "RMS, BENCHMARKS.md) or dtype='float64'")
        if not self.dt_max > 0:
            raise ValueError(f"dt_max must be > 0, got {self.dt_max!r}")
        if self.initial not in ("static", "rest"):
            raise ValueError(f"initial must be 'static' or 'rest', got {self.initial!r}")
        if not (self.stepsize_controller is None or isinstance(
                self.stepsize_controller, diffrax.AbstractAdaptiveStepSizeController)):
            raise ValueError(
                "stepsize_controller must be None (the fixed grid) or an adaptive diffrax "
                "controller such as diffrax.PIDController(rtol=1e-6, atol=1e-12), got "
                f"{type(self.stepsize_controller).__name__}")
        if not (self.max_steps > 0 and math.isfinite(self.max_steps)):
            raise ValueError(f"max_steps must be a finite number > 0, got {self.max_steps!r}")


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
    if config.stepsize_controller is None and all(is_concrete(getattr(p, k))
                                                  for k in _STEP_FIELDS):
        w = np.asarray(_highest_mode_rad_s(model, np), dtype=float).ravel()
        dt = 1.0 / (fs * substeps(fs, config.dt_max))
        coarse = w * dt > STABLE_STEP  # a NaN member: flagged invalid_parameters
        if np.any(coarse):
            w_max = float(np.max(w[coarse]))
            what = (f"integration step {dt:.3g} s is too coarse for the model's highest mode "
                    f"(~{w_max / (2 * math.pi):.3g} Hz): lower SimulationConfig.dt_max below "
                    f"{STABLE_STEP / w_max:.3g} s")
            if w.size == 1 or np.all(coarse):
                raise ValueError(what if w.size == 1 else f"every member: {what}")
            # A batch (simulate_batch with concrete parameters) runs the others.
            members = np.flatnonzero(coarse).tolist()
            shown = ", ".join(map(str, members[:10])) + (", ..." if len(members) > 10 else "")
            warnings.warn(f"members {shown} of {w.size}: {what}; they are flagged "
                          "RESULTS.step_too_coarse, the others run", stacklevel=3)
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
    `1 / (fs q)` (or with the adaptive steps of `config.stepsize_controller`, read on that
    grid), records the resonator acceleration at every grid point, low-passes it and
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
    _check_x64()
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


def simulate_batch(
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
    mesh: jax.sharding.Mesh | None = None,
) -> Signal:
    """`simulate` for a batch of members at once, the fast way to a sweep or a swarm.

    The same records as `jax.vmap(simulate)` (to 4e-8 of a record's peak: `tests/
    dynamics/test_simulate_batch.py`), 1.4-1.9 times faster on a CPU core (batch 64-256,
    `BENCHMARKS.md`): the batch is integrated as one ODE whose states are `(10, batch)`,
    each member a column, so every per-ball quantity is an `(n_balls, batch)` array and
    XLA's loops run along the batch, where under `vmap` they run along the few balls of
    each member. Each member keeps its own slip, statics, noise and result code.

    **Arguments:** as `simulate`, with a leading batch axis:

    - `model`, `operating`: what differs between members has a leading axis of the batch
      size; what does not is shared by all members: plain numbers and 0-d arrays
      (defaults such as `phase=0.0`, or a whole unbatched model), and one-dimensional
      profiles (`OperatingConditions.from_rpm(...)` or `.ramp(...)` built outside `vmap`).
      Build them with `jax.vmap` of a function that returns them, e.g.
      `jax.vmap(lambda w: (BearingModel.default(g, (OuterRaceFault(w, 5e-6),)),
      OperatingConditions.constant(30.0, 1000.0)))(widths)`.
    - `key`: a batch of PRNG keys, shape `(batch,)` (`jax.random.split(key, batch)`), or
      of legacy `PRNGKey`s, `(batch, 2)`; it sets the batch size.
    - `noise_std`: one value for all, or one per member.
    - `y0`: `None`, one state `(10,)` for all, or `(batch, 10)`.
    - `mesh`: spread the members over the devices of this `jax.sharding.Mesh` (every
      axis of it splits the batch), e.g. `jax.make_mesh((jax.device_count(),),
      ("batch",))`, by `jax.shard_map`: each device integrates its share, with no
      communication; the batch is padded to a multiple of the devices, and the records
      come back whole on every device and process (one gather). The records are
      those of one device to rounding (`tests/dynamics/test_sharding.py`, CPU devices
      forced by `XLA_FLAGS=--xla_force_host_platform_device_count=4`, and two
      processes joined by `jax.distributed.initialize`). Default: no sharding.

    **Returns:** a `Signal` whose fields carry the leading batch axis (`acceleration`
    `(batch, N)`, `t` `(batch, N)`, `result` `(batch,)`; `ok`, `(batch,)`, says which
    members succeeded). Differentiable, as `simulate`, and jittable
    (traced parameters are flagged per member in `result`, never raised; concrete ones
    are checked before, as by `simulate`).
    """
    _check_x64()
    keys = key
    if (isinstance(keys, jax.Array | np.ndarray) and keys.dtype == np.uint32
            and keys.ndim == 2 and keys.shape[1] == 2):
        keys = jax.random.wrap_key_data(keys)  # a batch of legacy PRNGKey arrays
    if not (isinstance(keys, jax.Array) and jnp.issubdtype(keys.dtype, jax.dtypes.prng_key)
            and keys.ndim == 1):
        raise ValueError(
            "simulate_batch: key must be a batch of PRNG keys of shape (batch,), e.g. "
            "jax.random.split(jax.random.key(0), batch) (or legacy keys, (batch, 2))"
        )
    batch = keys.shape[0]
    check_inputs(model, operating, duration, fs, config, band)
    model, operating = _with_batch_axis(as_float_arrays((model, operating)), batch)
    noise_std = jnp.asarray(noise_std, dtype=float)
    check_nonnegative("noise_std", noise_std)
    if noise_std.ndim == 0:
        noise_std = jnp.broadcast_to(noise_std, (batch,))
    if noise_std.shape != (batch,):
        raise ValueError(f"simulate_batch: noise_std must be one value or one per member "
                         f"({batch}), got shape {noise_std.shape}")
    warn_implausible(model, operating, fs, noise_std, states_only=config.save_states)
    if y0 is not None:
        y0 = jnp.asarray(y0, dtype=float)
        if y0.shape == (10,):
            y0 = jnp.broadcast_to(y0, (batch, 10))
        if y0.shape != (batch, 10):
            raise ValueError(f"y0 must have shape (10,) or ({batch}, 10), got {y0.shape}")
        check_finite("y0", y0)
    q = substeps(fs, config.dt_max)
    n_out = int(round(duration * fs))
    if mesh is not None and not isinstance(mesh, jax.sharding.Mesh):
        raise ValueError(f"mesh must be a jax.sharding.Mesh or None, got {type(mesh).__name__}")
    return _simulate_batch(model, operating, keys, noise_std, y0, n_out, q, float(fs),
                           config, mesh)


def _with_batch_axis(tree, batch: int):
    """`tree` with its 0-d arrays and one-dimensional profiles (shared by every member)
    broadcast to the batch; every other array must already lead with the batch axis (a
    `ValueError` naming the first that does not)."""
    def shared_profile(x):
        return isinstance(x, PiecewiseLinear) and x.times.ndim == 1

    def leading(path, x):
        name = ("model", "operating")[path[0].idx] + jtu.keystr(path[1:])
        if shared_profile(x):
            return jtu.tree_map(lambda a: jnp.broadcast_to(a, (batch, *a.shape)), x)
        if not eqx.is_array(x):
            return x
        if x.ndim == 0:
            return jnp.broadcast_to(x, (batch,))
        if x.shape[0] != batch:
            raise ValueError(
                f"simulate_batch: {name} has shape {x.shape}, but the batch has {batch} "
                "members (the keys): an array that differs between members needs the "
                "leading batch axis (build model and operating with jax.vmap of a "
                "function that returns them; 0-d values are shared)")
        return x

    return jtu.tree_map_with_path(leading, tree, is_leaf=shared_profile)


def _check_x64() -> None:
    if not jax.config.jax_enable_x64:
        raise ValueError(
            "jaxbearing needs float64 (micron deflections, energy and gradient accuracy; "
            "with SimulationConfig(dtype='float32') too, whose set-up, statics and "
            "kinematics stay float64): call jax.config.update('jax_enable_x64', True) at "
            "start-up"
        )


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


def _setup(model, operating, key, noise_std, y0, config):
    """One member's time-independent part: its vector field (slip drawn, statics solved),
    initial state, noise key and the checks of its inputs."""
    params_ok = _all_finite((model, operating)) & jnp.isfinite(noise_std) & (noise_std >= 0)
    slip_key, noise_key = jax.random.split(key)
    slip = SlipTable.draw(model.geometry.n_balls, key=slip_key)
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
    field = model.vector_field(operating, slip, support)
    return field, y0, noise_key, params_ok, eq_ok


def _integrate(field, y0, n_out, q, fs, config):
    """Integrate on the fixed grid; record the resonator acceleration and the largest
    displacement at every step (per column in the batch-last layout, axis 0 the states)."""
    if config.dtype == "float32":
        return _integrate_float32(field, y0, n_out, q, fs, config)
    dt = 1.0 / (fs * q)
    n_steps = n_out * q
    t1 = n_steps * dt

    def accelerometer(t, y, args):
        return resonator_acceleration(field.params, y), jnp.max(jnp.abs(y[:5]), axis=0)

    grid = jnp.linspace(0.0, t1, n_steps + 1)
    if config.stepsize_controller is None:
        subs = [diffrax.SubSaveAt(t0=True, steps=True, fn=accelerometer)]
        controller, dt0, max_steps = diffrax.StepTo(ts=grid), None, n_steps
    else:  # the solver's own steps; the accelerometer read on the grid (dense output)
        subs = [diffrax.SubSaveAt(ts=grid, fn=accelerometer)]
        controller, dt0 = _per_member_norm(config.stepsize_controller, y0), dt
        max_steps = max(1, math.ceil(config.max_steps * n_steps))
    if config.save_states:
        subs.append(diffrax.SubSaveAt(ts=jnp.arange(n_out) * (1.0 / fs)))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field),
        config.solver,
        t0=0.0,
        t1=t1,
        dt0=dt0,
        y0=y0,
        saveat=diffrax.SaveAt(subs=subs),
        stepsize_controller=controller,
        max_steps=max_steps,
        adjoint=config.adjoint,
        progress_meter=config.progress_meter,
        throw=False,
    )
    fine, displacement = sol.ys[0]
    states = sol.ys[1] if config.save_states else None
    return fine[:n_steps], displacement, states, sol.result


CHUNK_STEPS = 4096  # float32: integration steps per diffrax solve (whole samples, >= 1)


def piece_time(start, tau, dt):
    """The time in float64 seconds of a float32 piece's stage: the piece's `start`
    (float64 s) plus `tau` steps of `dt` s, `tau` counted from the piece's start in
    float32 (exact for a stage below 4096 steps to 2.4e-4 of a step)."""
    return start + jnp.asarray(tau).astype(jnp.float64) * dt


def _integrate_float32(field, y0, n_out, q, fs, config):
    """`_integrate` in float32 (`SimulationConfig(dtype="float32")`), on the fixed grid.

    The vector field computes per ball in float32 and its kinematics in float64
    (`VectorField.astype`). Two things float32 cannot hold are kept out of it:
    - **Large displacements.** The states are the deviations from an origin
      (`to_deviations`), the absolute state at the start of each piece of the run (a
      load change moves the pedestal by 32 um per 100 N, and deviations that large
      rounded to 3e-12 m put 22 % of a healthy record's RMS into noise).
    - **Late times.** diffrax keeps the solver's time in the states' dtype; float32
      seconds evaluate the stages of a step up to 1/16 of a step off their times by
      1 s, and the record drifted from float64's as the run went on. Each piece counts
      its time in steps from 0 (exact in float32: a stage's time to 2.4e-4 of a step
      below 4096 steps), and the field gets float64 seconds, the piece's start plus the
      offset.
    So the run is a `lax.scan` of solves of whole output samples, about `CHUNK_STEPS`
    steps each, the origin moved to each piece's start in float64 between them. No
    progress meter (each solve would draw its own)."""
    dtype = jnp.float32
    dt = 1.0 / (fs * q)
    per = max(1, min(n_out, CHUNK_STEPS // q))  # samples per piece
    chunks = -(-n_out // per)
    per = -(-n_out // chunks)  # the last piece may run past n_out; cut below
    steps = per * q
    if field.slip is not None:  # cast once, not per piece
        field = eqx.tree_at(lambda f: f.slip.xi, field, field.slip.xi.astype(dtype))
    grid = jnp.arange(steps + 1, dtype=dtype)
    sample_steps = jnp.arange(per, dtype=dtype) * q

    def piece(y_start, start):
        origin = y_start[:5]
        field32 = field.in_deviations(origin).astype(dtype)

        def vector_field(tau, z, args):  # tau: steps since the piece's start
            return field32(piece_time(start, tau, dt), z) * dtype(dt)

        def accelerometer(t, z, args):
            return (resonator_acceleration(field32.params, z, field32.offsets),
                    jnp.max(jnp.abs(z[:5]), axis=0))

        subs = [diffrax.SubSaveAt(t0=True, steps=True, fn=accelerometer),
                diffrax.SubSaveAt(t1=True)]
        if config.save_states:
            subs.append(diffrax.SubSaveAt(ts=sample_steps))
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(vector_field), config.solver, t0=grid[0], t1=grid[-1],
            dt0=None, y0=to_deviations(y_start, origin).astype(dtype),
            saveat=diffrax.SaveAt(subs=subs), stepsize_controller=diffrax.StepTo(ts=grid),
            max_steps=steps, adjoint=config.adjoint, throw=False)
        fine, displacement = sol.ys[0]

        def absolute(z):  # deviations (..., 10[, batch]) -> absolute float64 states
            axis = -1 if origin.ndim == 1 else -2  # the states' axis
            z = jnp.moveaxis(z.astype(float), axis, 0)
            o = origin.reshape(origin.shape[:1] + (1,) * (z.ndim - origin.ndim)
                               + origin.shape[1:])
            return jnp.moveaxis(from_deviations(z, o), 0, axis)

        y_end = absolute(sol.ys[1][0])
        states = absolute(sol.ys[2]) if config.save_states else None
        size = jnp.max(jnp.abs(y_end[:5]), axis=0)  # absolute: a slow runaway shows here
        return y_end, (fine[:steps], displacement[:steps], size, states, sol.result)

    starts = jnp.arange(chunks) * (steps * dt)  # float64 seconds
    _, (fine, displacement, sizes, states, results) = jax.lax.scan(piece, y0, starts)

    def joined(x, n):  # (chunks, per piece, ...) -> (n, ...), in float64
        return x.reshape(-1, *x.shape[2:])[:n].astype(float)

    n_steps = n_out * q
    fine, displacement = joined(fine, n_steps), joined(displacement, n_steps)
    # each piece's end in absolute displacements too (the last one is the final state,
    # whose size and finiteness the float64 record has as well)
    displacement = jnp.concatenate([displacement, sizes.astype(float)])
    states = None if states is None else joined(states, n_out)
    # the worst piece's code (0 is success)
    result = jtu.tree_map(lambda v: jnp.max(v, axis=0), results)
    return fine, displacement, states, result


def _per_member_norm(controller, y0):
    """A batch-last state `(10, batch)` is one ODE with one step for every member: the
    controller's error norm becomes the RMS over each member's states, maximised over the
    members (the default RMS over the whole batch would let 63 quiet members hide one
    member's error). A single member's state `(10,)` keeps the controller as given."""
    if y0.ndim < 2 or not hasattr(controller, "norm"):
        return controller

    def worst_member(y):
        # a member already non-finite (NaN parameters) is flagged in its own result and
        # left out, so that it does not reject every step of the others
        e = jnp.sqrt(jnp.mean(jnp.square(y), axis=0))
        return jnp.max(jnp.where(jnp.isfinite(e), e, 0.0))

    return eqx.tree_at(lambda c: c.norm, controller, worst_member)


def _finish(model, fine, displacement, states, solver_result, noise_key, noise_std,
            params_ok, eq_ok, n_out, q, fs, fixed_grid=True) -> Signal:
    """One member's record: decimated, noisy, and its result code."""
    dt = 1.0 / (fs * q)
    accel = decimate(fine, q)[:n_out]
    accel = accel + noise_std * jax.random.normal(noise_key, accel.shape)
    # Lowest priority first: a later, more specific cause overrides an earlier one.
    result = RESULTS.promote(solver_result)
    # A solver that stopped early (an adaptive run out of steps) leaves the rest of the
    # record unfilled (inf; NaN after the decimation filter): its own code says why, not a
    # runaway or a NaN.
    solver_ok = solver_result == diffrax.RESULTS.successful
    runaway = solver_ok & (jnp.max(displacement) > RUNAWAY_M)
    result = RESULTS.where(runaway, RESULTS.runaway, result)
    finite = jnp.all(jnp.isfinite(fine)) & jnp.all(jnp.isfinite(displacement))
    result = RESULTS.where(finite | ~solver_ok, result, RESULTS.nonfinite_state)
    result = RESULTS.where(eq_ok, result, RESULTS.equilibrium_failed)
    if fixed_grid:  # an adaptive controller keeps its own steps stable
        step_ok = _highest_mode_rad_s(model) * dt <= STABLE_STEP
        result = RESULTS.where(step_ok, result, RESULTS.step_too_coarse)
    result = RESULTS.where(params_ok, result, RESULTS.invalid_parameters)
    t_out = jnp.arange(n_out) * (1.0 / fs)
    return Signal(t_out, accel, fs, dt, states, result, eq_ok)


@eqx.filter_jit
def _simulate(model, operating, key, noise_std, y0, n_out, q, fs, config) -> Signal:
    field, y0, noise_key, params_ok, eq_ok = _setup(model, operating, key, noise_std, y0,
                                                    config)
    fine, displacement, states, solver_result = _integrate(field, y0, n_out, q, fs, config)
    return _finish(model, fine, displacement, states, solver_result, noise_key, noise_std,
                   params_ok, eq_ok, n_out, q, fs, config.stepsize_controller is None)


def _batch_last(tree):
    """Every array of `tree` with its leading batch axis moved last."""
    return jtu.tree_map(lambda x: jnp.moveaxis(x, 0, -1), tree)


@eqx.filter_jit
def _simulate_batch(model, operating, key, noise_std, y0, n_out, q, fs, config,
                    mesh=None) -> Signal:
    batch = key.shape[0]
    extra = 0 if mesh is None else -batch % mesh.devices.size
    if extra:  # a multiple of the devices: copies of the last member, dropped at the end
        def pad(x):
            return jnp.concatenate([x, jnp.repeat(x[-1:], extra, axis=0)])

        model, operating, key, noise_std, y0 = jtu.tree_map(
            pad, (model, operating, key, noise_std, y0))
    y0_axis = None if y0 is None else 0
    field, y0, noise_key, params_ok, eq_ok = jax.vmap(
        _setup, in_axes=(0, 0, 0, 0, y0_axis, None))(model, operating, key, noise_std, y0,
                                                      config)
    # One ODE for the whole batch, each member a column: the per-ball arrays are
    # (n_balls, batch), so XLA's loops run along the batch (module docstring).
    arrays, static = eqx.partition(field, eqx.is_array)
    arrays, y0 = _batch_last((arrays, y0))

    def batch_last_field(arrays):
        field = eqx.combine(arrays, static)
        profiles = (field.operating.speed_hz, field.operating.load_n)
        return eqx.tree_at(  # the profiles say they are batch-last (knots on axis 0)
            lambda f: (f.operating.speed_hz, f.operating.load_n), field,
            tuple(PiecewiseLinear.columns(p.times, p.values, p.name) for p in profiles))

    def run(arrays, y0, model, noise_key, noise_std, params_ok, eq_ok):
        fine, displacement, states, solver_result = _integrate(
            batch_last_field(arrays), y0, n_out, q, fs, config)
        if states is not None:
            states = jnp.moveaxis(states, -1, 0)
        return jax.vmap(_finish, in_axes=(0, 1, 1, 0 if states is not None else None, None,
                                          0, 0, 0, 0, None, None, None, None))(
            model, fine, displacement, states, solver_result, noise_key, noise_std,
            params_ok, eq_ok, n_out, q, fs, config.stepsize_controller is None)

    inputs = (arrays, y0, model, noise_key, noise_std, params_ok, eq_ok)
    if mesh is not None:
        # Each device integrates and finishes its own members, with no communication
        # (the statics before are solved for the whole batch: lineax's solves do not
        # run inside shard_map).
        axes = mesh.axis_names
        first = jax.sharding.PartitionSpec(axes)

        def last(x):
            return jax.sharding.PartitionSpec(*(None,) * (x.ndim - 1), axes)

        specs = (*jtu.tree_map(last, (arrays, y0)),
                 *jtu.tree_map(lambda _: first, inputs[2:]))
        inputs = jtu.tree_map(lambda x, spec: _place(x, mesh, spec), inputs, specs)
        run = jax.shard_map(run, mesh=mesh, in_specs=specs, out_specs=first,
                            check_vma=False)
    out = run(*inputs)
    if mesh is not None:  # the records gathered, whole on every device and process
        out = jtu.tree_map(lambda x: _place(x, mesh, jax.sharding.PartitionSpec()), out)
    return jtu.tree_map(lambda x: x[:batch], out) if extra else out


def _place(x, mesh, spec):
    """`x` laid out over `mesh` as `spec`: `jax.reshard` on a mesh of explicit axes (the
    default of `jax.make_mesh`), a sharding constraint on one of automatic axes."""
    sharding = jax.sharding.NamedSharding(mesh, spec)
    explicit = jax.sharding.AxisType.Explicit
    if all(t == explicit for t in mesh.axis_types):
        return jax.reshard(x, sharding)
    return jax.lax.with_sharding_constraint(x, sharding)
