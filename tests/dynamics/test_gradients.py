"""Gradients through the diffrax simulation against central finite differences."""

import dataclasses

import jax
import jax.numpy as jnp
import pytest
from helpers import CWRU, FS, RPM, central_difference

import jaxbearing as jb


OPERATING = jb.OperatingConditions.from_rpm(RPM)
DURATION = 0.02  # two outer-race impacts at 1797 rpm


def _rms_of(name, key):
    base = jb.BearingModel.default(CWRU, faults=(jb.OuterRaceFault(0.05, 5e-6, 1.6 * jnp.pi),))

    def rms(value):
        if name == "depth":
            model = dataclasses.replace(
                base, faults=(dataclasses.replace(base.faults[0], depth=value),)
            )
        else:
            model = dataclasses.replace(
                base, params=dataclasses.replace(base.params, **{name: value})
            )
        sig = jb.simulate(model, OPERATING, duration=DURATION, fs=FS, key=key)
        return jnp.sqrt(jnp.mean(sig.acceleration**2))

    x0 = getattr(base.params, name) if name != "depth" else base.faults[0].depth
    return rms, float(x0)


@pytest.mark.parametrize("name", ["kr", "kb", "c", "depth"])
def test_gradient_of_rms_matches_finite_differences(name, getkey):
    rms, x0 = _rms_of(name, getkey())
    grad = float(jax.grad(rms)(jnp.asarray(x0)))
    fd = float(central_difference(lambda x: rms(jnp.asarray(x)), x0, rel_step=1e-5))
    assert jnp.isfinite(grad)
    assert grad != 0.0
    assert grad == pytest.approx(fd, rel=1e-3)
