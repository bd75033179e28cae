"""Bad input gets a ValueError that names the problem."""

import dataclasses

import jax
import pytest
from helpers import CWRU, FS, RPM

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)


@pytest.mark.parametrize("name", ["ms", "mp", "mr", "ks", "kp", "kr", "kb"])
def test_nonpositive_masses_and_stiffnesses_are_rejected(name):
    with pytest.raises(ValueError, match=f"{name} must be > 0"):
        jb.ModelParameters.from_dict({name: -1.0})


@pytest.mark.parametrize("name", jb.PARAMETER_NAMES)
def test_nan_parameters_are_rejected(name):
    with pytest.raises(ValueError, match=f"{name} must be finite"):
        jb.ModelParameters.from_dict({name: float("nan")})


def test_negative_damping_and_bad_slip_are_rejected():
    with pytest.raises(ValueError, match="cr must be >= 0"):
        jb.ModelParameters(cr=-5.0)
    with pytest.raises(ValueError, match="slip must lie in"):
        jb.ModelParameters(slip=0.5)


def test_unknown_parameter_name_is_rejected():
    with pytest.raises(ValueError, match="unknown parameter name"):
        jb.ModelParameters.from_dict({"k_r": 1e9})


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: jb.OuterRaceFault(width=7.0, depth=1e-5), "a full turn"),
        (lambda: jb.InnerRaceFault(width=0.0, depth=1e-5), "width must be > 0"),
        (lambda: jb.BallFault(width=0.1, depth=-1e-6), "depth must be >= 0"),
        (lambda: jb.OuterRaceFault(width=float("nan"), depth=1e-5), "width must be finite"),
    ],
)
def test_bad_spalls_are_rejected(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_operating_conditions_are_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        jb.OperatingConditions.sampled([0.0, 1.0, 0.5], [10.0, 20.0, 30.0])
    with pytest.raises(ValueError, match="shaft speed"):
        jb.OperatingConditions.constant(-3.0)
    with pytest.raises(ValueError, match="radial load"):
        jb.OperatingConditions.constant(30.0, float("nan"))


def test_sampling_rate_too_low_for_requested_band(getkey):
    model = jb.BearingModel.default(CWRU)
    with pytest.raises(ValueError, match="too low for the requested band"):
        jb.simulate(model, OPERATING, duration=0.01, fs=12_000.0, key=getkey(),
                    band=(10_000.0, 20_000.0))


def test_bad_duration_fs_and_step(getkey):
    model = jb.BearingModel.default(CWRU)
    with pytest.raises(ValueError, match="duration must be"):
        jb.simulate(model, OPERATING, duration=-1.0, fs=FS, key=getkey())
    with pytest.raises(ValueError, match="fs must be"):
        jb.simulate(model, OPERATING, duration=0.1, fs=float("nan"), key=getkey())
    with pytest.raises(ValueError, match="too coarse"):
        jb.simulate(model, OPERATING, duration=0.01, fs=FS, key=getkey(),
                    config=jb.SimulationConfig(dt_max=1e-4))
    bad_ball = dataclasses.replace(model, faults=(jb.BallFault(0.1, 1e-6, ball=12),))
    with pytest.raises(ValueError, match="ball"):
        jb.simulate(bad_ball, OPERATING, duration=0.01, fs=FS, key=getkey())


def test_float32_is_refused_with_a_clear_message(getkey):
    model = jb.BearingModel.default(CWRU)
    jax.config.update("jax_enable_x64", False)
    try:
        with pytest.raises(ValueError, match="float64"):
            jb.simulate(model, OPERATING, duration=0.01, fs=FS, key=getkey())
    finally:
        jax.config.update("jax_enable_x64", True)
