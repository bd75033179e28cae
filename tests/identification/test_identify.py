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


def test_refinement_from_a_perturbed_optimum_returns_toward_the_truth(problem):
    to_x, to_z = problem.unit_box()
    truth = _x(problem, TRUE)
    x0 = truth * jnp.array([1.15, 1.3, 0.8, 1.5, 0.8])
    start = float(problem.refine_loss(x0))
    x, value, steps = jb.refine(problem, x0, steps=6)
    assert steps == 6
    # Measured: 0.351 -> 0.051, against 0.046 at the truth.
    assert value < 0.2 * start
    assert value < 1.3 * float(problem.refine_loss(truth))
    # In the unit search box, kr, cr, kb and the depth all move toward the truth
    # (measured |dz| 0.030 -> 0.018, 0.088 -> 0.037, 0.097 -> 0.047, 0.048 -> 0.001); the
    # clearance does not (0.088 -> 0.138): the loss hardly sees it (a sloppy direction).
    before = np.abs(np.asarray(to_z(x0) - to_z(truth)))
    after = np.abs(np.asarray(to_z(x) - to_z(truth)))
    for name in ("kr", "cr", "kb", "depth"):
        i = problem.names.index(name)
        assert after[i] < 0.7 * before[i], name
    assert bool(jnp.all(x >= jnp.asarray(problem.lower))) and bool(
        jnp.all(x <= jnp.asarray(problem.upper)))


@pytest.mark.slow
def test_refinement_survives_a_failed_simulation(problem):
    # A resonator mass of 1e-4 kg makes the step unstable: the loss is the penalty and its
    # gradient NaN. Refinement must keep its best point instead of crashing or returning
    # NaN (it used to raise EquinoxRuntimeError).
    names = ("kr", "mr")
    bad = jb.make_problem(problem.model, problem.operating, np.zeros(1200), FS,
                          band=(2500.0, 4500.0), target_hz=107.0, names=names,
                          bounds={"kr": (1e8, 1e10), "mr": (1e-5, 2.0)},
                          key=jax.random.key(0), duration=0.05, nperseg=256)
    x0 = jnp.asarray([3e9, 1e-4])
    x, value, steps = jb.refine(bad, x0, steps=3)
    assert steps == 3
    assert value == jb.identification._pso.PENALTY
    np.testing.assert_allclose(np.asarray(x), np.asarray(x0), rtol=1e-12)
    with pytest.raises(ValueError, match="non-negative integer"):
        jb.refine(bad, x0, steps=-1)


@pytest.mark.slow
def test_identify_runs_swarm_then_refinement(problem):
    res = jb.identify(problem, key=jax.random.key(3), n_particles=8, n_iterations=3,
                      refine_steps=3)
    assert res.simulations >= 8 * 4
    # The reported losses are the refinement loss at the reported points (bookkeeping that
    # can be wrong: one objective, two phases), and the swarm's best is its feature loss.
    swarm_x = _x(problem, res.swarm_parameters)
    fit_x = _x(problem, res.parameters)
    assert res.loss_swarm == pytest.approx(float(problem.refine_loss(swarm_x)), rel=1e-9)
    assert res.loss_refined == pytest.approx(float(problem.refine_loss(fit_x)), rel=1e-9)
    assert res.feature_loss_swarm == pytest.approx(float(problem.swarm_loss(swarm_x)),
                                                   rel=1e-9)
    assert res.history_best[-1] == pytest.approx(res.feature_loss_swarm, rel=1e-9)
    assert res.history_best.shape == (4,)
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
    assert data["fault"]["kind"] == "outer_race"
    assert data["smoothing"] == {"sharpness": 0.05, "hard": False}
    # simulate --params replays it as it is: parameters, fault and smoothing.
    again = tmp_path / "again.npz"
    assert main(["simulate", "--rpm", "1797", "--duration", "0.02", "--params", str(out),
                 "--out", str(again)]) == 0
    replay = np.load(again)
    assert str(replay["fault"]) == "outer"
    assert float(replay["depth"]) == data["fault"]["depth"]
    assert float(replay["width"]) == data["fault"]["width"]
    assert float(replay["sharpness"]) == 0.05
    assert json.loads(str(replay["parameters"])) == data["parameters"]
    # An explicit option still overrides what the file says.
    assert main(["simulate", "--rpm", "1797", "--duration", "0.02", "--params", str(out),
                 "--fault", "none", "--sharpness", "1", "--out", str(again)]) == 0
    replay = np.load(again)
    assert str(replay["fault"]) == "none" and float(replay["sharpness"]) == 1.0
    capsys.readouterr()
    assert main(["identify", str(npz), "--particles", "1", "--out", str(out)]) == 2
    assert "--particles" in capsys.readouterr().err


def test_unit_box_round_trip(problem):
    to_x, to_z = problem.unit_box()
    x = _x(problem, TRUE)
    np.testing.assert_allclose(np.asarray(to_x(to_z(x))), np.asarray(x), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(to_x(jnp.zeros(5))), problem.lower, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(to_x(jnp.full(5, 2.0))), problem.upper, rtol=1e-12)
