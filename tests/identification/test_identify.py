"""Identification: losses, gradients through the simulation, refinement, the swarm on a
synthetic record, and the `jaxbearing identify` contract."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import CWRU, RPM, central_difference

import jaxbearing as jb


FS = 12_000.0
OPERATING = jb.OperatingConditions.from_rpm(RPM)
TRUE = {"kr": 2.7408e8, "cr": 1516.6, "kb": 7e9, "c": 2e-6, "depth": 3e-6}


def _model(params, depth):
    p = jb.ModelParameters.from_dict(params, base=jb.ModelParameters.for_bearing(CWRU))
    return jb.BearingModel(CWRU, p, (jb.OuterRaceFault(width=0.02, depth=depth),),
                           jb.Smoothing(0.05))


@pytest.fixture(scope="module")
def problem():
    truth = _model({k: v for k, v in TRUE.items() if k != "depth"}, TRUE["depth"])
    measured = jb.simulate(truth, OPERATING, duration=0.3, fs=FS, key=jax.random.key(42),
                           config=jb.SimulationConfig(dt_max=4e-6))
    template = _model({}, 5e-6)
    return jb.make_problem(template, OPERATING, measured.acceleration_g, FS,
                           band=(2500.0, 4500.0), target_hz=float(CWRU.bpfo(RPM / 60)),
                           key=jax.random.key(0), duration=0.1, nperseg=512)


def _x(problem, values):
    return jnp.asarray([values[n] for n in problem.names])


def test_losses_are_smallest_near_the_truth(problem):
    truth = _x(problem, TRUE)
    off = truth * jnp.array([1.3, 1.5, 0.6, 2.0, 0.5])
    assert float(problem.swarm_loss(truth)) < 0.5 * float(problem.swarm_loss(off))
    assert float(problem.refine_loss(truth)) < 0.5 * float(problem.refine_loss(off))
    # A particle whose simulation blows up (absurd stiffness: the step is unstable) gets a
    # finite penalty. Traced, as in the swarm, so the pre-jit range check does not apply;
    # with concrete values `simulate` refuses the step with a ValueError instead.
    absurd = truth.at[0].set(1e16)
    assert float(eqx.filter_jit(problem.swarm_loss)(absurd)) == jb.identification._pso.PENALTY
    with pytest.raises(ValueError, match="too coarse"):
        problem.swarm_loss(absurd)


def test_refinement_gradient_matches_finite_differences(problem):
    x0 = _x(problem, TRUE) * jnp.array([1.1, 1.2, 0.9, 1.3, 0.8])
    grad = jax.grad(problem.refine_loss)(x0)
    for i in range(len(problem.names)):
        fd = central_difference(
            lambda v: float(problem.refine_loss(x0.at[i].set(v))), float(x0[i]), 1e-4)
        assert float(grad[i]) == pytest.approx(fd, rel=1e-3, abs=1e-12), problem.names[i]


def test_refinement_lowers_the_loss(problem):
    x0 = _x(problem, TRUE) * jnp.array([1.15, 1.3, 0.8, 1.5, 0.8])
    start = float(problem.refine_loss(x0))
    x, value, steps = jb.refine(problem, x0, steps=6)
    assert steps > 0
    assert value < 0.9 * start
    assert bool(jnp.all(x >= jnp.asarray(problem.lower))) and bool(
        jnp.all(x <= jnp.asarray(problem.upper)))


def test_identify_runs_swarm_then_refinement(problem):
    res = jb.identify(problem, key=jax.random.key(3), n_particles=8, n_iterations=3,
                      refine_steps=3)
    assert res.simulations >= 8 * 4
    assert res.loss_refined <= res.loss_swarm
    assert res.history_best.shape == (4,) and np.all(np.diff(res.history_best) <= 0)
    for name, value in res.parameters.items():
        lo, hi = jb.identification._identify.DEFAULT_FREE[name]
        assert lo <= value <= hi


def test_problem_rejects_unknown_names():
    with pytest.raises(ValueError, match="cannot identify 'mass'"):
        jb.make_problem(_model({}, 5e-6), OPERATING, np.random.default_rng(0).normal(
            size=6000), FS, band=(2000.0, 4000.0), target_hz=107.0, names=["mass"],
            bounds={"mass": (0.1, 1.0)}, key=jax.random.key(0))


def test_identify_cli_contract(tmp_path, capsys):
    from jaxbearing.cli import main

    npz = tmp_path / "or.npz"
    assert main(["simulate", "--fault", "outer", "--rpm", "1797", "--duration", "0.5",
                 "--fs", "12000", "--out", str(npz)]) == 0
    out = tmp_path / "params.json"
    assert main(["identify", str(npz), "--particles", "4", "--iterations", "1",
                 "--refine-steps", "1", "--duration", "0.1", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert set(data["parameters"]) == set(jb.PARAMETER_NAMES)
    for key in ("loss_swarm", "loss_refined", "simulations"):
        assert key in data
    assert data["loss_refined"] <= data["loss_swarm"]
    assert data["fault"]["kind"] == "outer_race"
    # simulate --params accepts it as it is.
    assert main(["simulate", "--rpm", "1797", "--duration", "0.02", "--params", str(out),
                 "--out", str(tmp_path / "again.npz")]) == 0
    capsys.readouterr()
    assert main(["identify", str(npz), "--particles", "1", "--out", str(out)]) == 2
    assert "--particles" in capsys.readouterr().err


def test_unit_box_round_trip(problem):
    to_x, to_z = problem.unit_box()
    x = _x(problem, TRUE)
    np.testing.assert_allclose(np.asarray(to_x(to_z(x))), np.asarray(x), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(to_x(jnp.zeros(5))), problem.lower, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(to_x(jnp.full(5, 2.0))), problem.upper, rtol=1e-12)
