"""Identification: the objective, derivatives through the simulation (reverse and forward
mode), Levenberg-Marquardt refinement, the swarm on a synthetic record, identifiability,
and the `jaxbearing identify` contract."""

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
TRUE = {"kr": 2.7408e8, "cr": 1516.6, "kb": 7e9, "c": 2e-6, "depth": 3e-6, "noise": 0.5}


def _model(params, depth):
    p = jb.ModelParameters.from_dict(params, base=jb.ModelParameters.for_bearing(CWRU))
    return jb.BearingModel(CWRU, p, (jb.OuterRaceFault(width=0.02, depth=depth),),
                           jb.Smoothing(0.05))


@pytest.fixture(scope="module")
def problem():
    truth = _model({k: v for k, v in TRUE.items() if k not in ("depth", "noise")},
                   TRUE["depth"])
    measured = jb.simulate(truth, OPERATING, duration=0.3, fs=FS, key=jax.random.key(42),
                           noise_std=TRUE["noise"], config=jb.SimulationConfig(dt_max=4e-6))
    template = _model({}, 5e-6)
    return jb.make_problem(template, OPERATING, measured.acceleration_g, FS,
                           band=(2500.0, 4500.0), target_hz=float(CWRU.bpfo(RPM / 60)),
                           key=jax.random.key(0), duration=0.1)


def _x(problem, values):
    return jnp.asarray([values[n] for n in problem.names])


def test_losses_are_smallest_near_the_truth(problem):
    truth = _x(problem, TRUE)
    off = truth * jnp.array([1.3, 1.5, 0.6, 2.0, 0.5, 3.0])
    assert float(problem.feature_loss(truth)) < 0.5 * float(problem.feature_loss(off))
    assert float(problem.loss(truth)) < 0.5 * float(problem.loss(off))
    # The objective is the sum of squares of the residuals the Fisher information uses.
    assert float(problem.loss(truth)) == pytest.approx(
        float(jnp.sum(problem.residuals(truth) ** 2)), rel=1e-12)
    # A particle whose simulation blows up (absurd stiffness: the step is unstable) gets a
    # finite penalty. Traced, as in the swarm, so the pre-jit range check does not apply;
    # with concrete values `simulate` refuses the step with a ValueError instead.
    absurd = truth.at[0].set(1e16)
    assert float(eqx.filter_jit(problem.loss)(absurd)) == jb.identification._pso.PENALTY
    assert float(eqx.filter_jit(problem.feature_loss)(absurd)) == \
        jb.identification._pso.PENALTY
    with pytest.raises(ValueError, match="too coarse"):
        problem.loss(absurd)
    # The swarm's objective (one simulate_batch for all particles) is the same loss, the
    # blown-up particle included.
    xs = jnp.stack([truth, off, absurd])
    batch = np.asarray(eqx.filter_jit(problem.batch_loss)(xs))
    assert batch[:2] == pytest.approx([float(problem.loss(truth)), float(problem.loss(off))],
                                      rel=1e-9)
    assert batch[2] == jb.identification._pso.PENALTY


def test_derivatives_match_finite_differences(problem):
    # Reverse mode (the loss's gradient, default adjoint) and forward mode (the residuals'
    # Jacobian through diffrax.ForwardMode, used by Levenberg-Marquardt and the Fisher
    # information) against central differences.
    import diffrax

    x0 = _x(problem, TRUE) * jnp.array([1.1, 1.2, 0.9, 1.3, 0.8, 1.2])
    grad = jax.grad(problem.loss)(x0)
    forward = jb.SimulationConfig(dt_max=problem.config.dt_max, adjoint=diffrax.ForwardMode())
    _, jvp = jax.linearize(lambda x: problem.residuals(x, forward), x0)
    for i in range(len(problem.names)):
        fd = central_difference(
            lambda v: float(problem.loss(x0.at[i].set(v))), float(x0[i]), 1e-4)
        assert float(grad[i]) == pytest.approx(fd, rel=1e-3, abs=1e-12), problem.names[i]
        column = np.asarray(jvp(jnp.zeros(len(x0)).at[i].set(1.0)))
        h = 1e-4 * float(x0[i])
        fd_col = (np.asarray(problem.residuals(x0.at[i].add(h)))
                  - np.asarray(problem.residuals(x0.at[i].add(-h)))) / (2 * h)
        np.testing.assert_allclose(column, fd_col, rtol=2e-3,
                                   atol=2e-3 * np.max(np.abs(fd_col)),
                                   err_msg=problem.names[i])
    # Forward mode through the default (reverse-mode) adjoint is refused by diffrax.
    with pytest.raises(TypeError, match="forward-mode"):
        jax.jvp(problem.loss, (x0,), (jnp.ones(len(x0)),))


def test_refinement_from_a_perturbed_optimum_returns_toward_the_truth(problem):
    to_x, to_z = problem.unit_box()
    truth = _x(problem, TRUE)
    x0 = truth * jnp.array([1.15, 1.3, 0.8, 1.5, 0.8, 1.5])
    start = float(problem.loss(x0))
    x, value, accepted, history = jb.refine(problem, x0, steps=4)
    assert 1 <= accepted <= history.size <= 4
    # The value returned is the objective at the point returned.
    assert value == pytest.approx(float(problem.loss(x)), rel=1e-9)
    assert value < 0.2 * start
    assert value < 1.3 * float(problem.loss(truth))
    before = np.abs(np.asarray(to_z(x0) - to_z(truth)))
    after = np.abs(np.asarray(to_z(x) - to_z(truth)))
    for name in ("kr", "cr", "kb", "depth", "noise"):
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
    noise = np.random.default_rng(0).normal(size=1200)
    bad = jb.make_problem(problem.model, problem.operating, noise, FS,
                          band=(2500.0, 4500.0), target_hz=107.0, names=names,
                          bounds={"kr": (1e8, 1e10), "mr": (1e-5, 2.0)},
                          key=jax.random.key(0), duration=0.05, nperseg=256)
    x0 = jnp.asarray([3e9, 1e-4])
    x, value, accepted, _ = jb.refine(bad, x0, steps=3)
    assert accepted == 0
    assert value == jb.identification._pso.PENALTY
    np.testing.assert_allclose(np.asarray(x), np.asarray(x0), rtol=1e-12)
    with pytest.raises(ValueError, match="non-negative integer"):
        jb.refine(bad, x0, steps=-1)


@pytest.mark.slow
def test_identify_runs_swarm_then_refinement(problem):
    res = jb.identify(problem, key=jax.random.key(3), n_particles=8, n_iterations=3,
                      refine_steps=3)
    assert res.simulations >= 8 * 4
    # One objective, two phases: both reported losses are `problem.loss` at the reported
    # points, and the swarm's best-so-far history ends at the swarm's loss.
    swarm_x = _x(problem, res.swarm_parameters)
    fit_x = _x(problem, res.parameters)
    assert res.loss_swarm == pytest.approx(float(problem.loss(swarm_x)), rel=1e-9)
    assert res.loss_refined == pytest.approx(float(problem.loss(fit_x)), rel=1e-9)
    assert res.feature_loss_swarm == pytest.approx(float(problem.feature_loss(swarm_x)),
                                                   rel=1e-9)
    assert res.history_best[-1] == pytest.approx(res.loss_swarm, rel=1e-9)
    assert res.uncertainty is not None and res.uncertainty.names == problem.names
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
    capsys.readouterr()
    assert main(["identify", str(npz), "--particles", "4", "--iterations", "1",
                 "--refine-steps", "1", "--duration", "0.1", "--quiet",
                 "--out", str(out)]) == 0
    assert capsys.readouterr().out == ""  # --quiet: no bars, no summary
    data = json.loads(out.read_text())
    assert set(data["parameters"]) == set(jb.PARAMETER_NAMES)
    for key in ("loss_swarm", "loss_refined", "simulations", "smoothing", "fault",
                "uncertainty", "noise_std"):
        assert key in data
    assert set(data["uncertainty"]["standard_error"]) == set(data["identified"])
    assert data["noise_std"] == data["identified"]["noise"]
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
    # The identified noise keeps its spectral density at simulate's default 48 kHz.
    assert float(replay["noise_std"]) == pytest.approx(data["noise_std"] * 2.0, rel=1e-12)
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
    np.testing.assert_allclose(np.asarray(to_x(jnp.zeros(6))), problem.lower, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(to_x(jnp.full(6, 2.0))), problem.upper, rtol=1e-12)


def test_small_recovery_without_the_inverse_crime():
    # The measured record comes from another simulation than the search's: hard
    # switches, a 4x finer step, its own slip draw, and noise at the CWRU records'
    # signal-to-noise ratio (4). The envelope band comes from the kurtogram. Only kr, cr
    # and the noise are free here (kb, clearance and depth fixed at the truth's), so the
    # test stays small; the resonance must come back within 5 %.
    # experiments/identify_cwru.py runs the full version: 3 resonances x 5 seeds, every
    # parameter free.
    params = jb.ModelParameters.from_dict(
        {"kb": 7e9, "c": 2e-6}, base=jb.ModelParameters.for_bearing(CWRU).with_resonance(
            3500.0, 0.05))
    truth = jb.BearingModel(CWRU, params, (jb.OuterRaceFault(width=0.02, depth=3e-6),),
                            jb.Smoothing(hard=True))
    clean = jb.simulate(truth, OPERATING, duration=0.5, fs=FS, key=jax.random.key(7),
                        config=jb.SimulationConfig(dt_max=1e-6))
    a = np.asarray(clean.acceleration_g)
    measured = a + np.std(a) / 4.0 * np.random.default_rng(0).normal(size=a.size)
    band = jb.diagnose(measured, FS, RPM / 60, CWRU).band_hz
    template = _model({"kb": 7e9, "c": 2e-6}, 3e-6)
    problem = jb.make_problem(template, OPERATING, measured, FS, band=band,
                              target_hz=float(CWRU.bpfo(RPM / 60)),
                              names=("kr", "cr", "noise"), duration=0.1,
                              key=jax.random.key(8))
    res = jb.identify(problem, key=jax.random.key(9), n_particles=6, n_iterations=3,
                      refine_steps=4)
    found = problem.model_at(_x(problem, res.parameters)).params
    f_found = float(jb.identification.resonance_hz(found))
    f_true = float(jb.identification.resonance_hz(params))
    assert f_true == pytest.approx(3500.0, rel=1e-9)
    assert abs(f_found / f_true - 1) < 0.05, f_found
    # The uncertainty says the resonance is known to better than 5 %.
    unc = res.uncertainty.derived["resonance_hz"]
    assert unc["value"] == pytest.approx(f_found, rel=1e-9)
    assert unc["relative_standard_error"] < 0.05


def test_refinement_starts_are_distinct_personal_bests(problem):
    from types import SimpleNamespace

    from jaxbearing.identification._identify import refine_starts

    to_x, to_u = problem.search_coordinates()
    truth = _x(problem, TRUE)
    # Four personal bests: the best, a near twin of it (0.01 of the box away), a distant
    # one, and a failed one (penalty).
    u = to_u(truth)
    span = to_u(jnp.asarray(problem.upper)) - to_u(jnp.asarray(problem.lower))
    best_u = jnp.stack([u, u + 0.01 * span / np.sqrt(6), u - 0.3 * span, u + 0.2 * span])
    best_f = jnp.asarray([0.1, 0.11, 0.5, jb.identification._pso.PENALTY])
    solution = SimpleNamespace(state=SimpleNamespace(best_u=best_u, best_f=best_f),
                               x=truth)
    starts = refine_starts(problem, solution, 3)
    assert len(starts) == 2  # the twin and the failed one are skipped
    np.testing.assert_allclose(np.asarray(starts[0]), np.asarray(truth), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(starts[1]), np.asarray(to_x(u - 0.3 * span)),
                               rtol=1e-12)
    with pytest.raises(ValueError, match="n_starts"):
        jb.identify(problem, key=jax.random.key(0), n_starts=0)
    with pytest.raises(ValueError, match="damping"):
        jb.refine(problem, truth, steps=1, damping=-1.0)


def test_poor_fits_are_flagged():
    from types import SimpleNamespace

    from jaxbearing.identification._identify import _warn_if_poor

    names = ("kr", "cr", "kb", "c", "depth", "noise")
    problem = SimpleNamespace(names=names,
                              target=SimpleNamespace(features=jnp.asarray([0.66, 3.0])))
    good = SimpleNamespace(at_bound={"c": "lower"}, decrement=0.001, loss=0.1)
    x = jnp.asarray([1e9, 1e3, 7e9, 2e-6, 3e-6, 0.5])  # noise 0.5 m/s^2 = 0.05 g
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_if_poor(problem, x, good)  # nothing to say
    at_bounds = SimpleNamespace(at_bound=dict.fromkeys(names[:4], "upper"), decrement=0.0,
                                loss=0.1)
    with pytest.warns(RuntimeWarning, match="4 of the 6 free parameters ended at the"):
        _warn_if_poor(problem, x, at_bounds)
    with pytest.warns(RuntimeWarning, match="explains the record as noise"):
        _warn_if_poor(problem, x.at[5].set(7.9), good)  # 0.81 g of noise, 0.66 g RMS
    not_minimum = SimpleNamespace(at_bound={}, decrement=0.19, loss=2.4)
    with pytest.warns(RuntimeWarning, match="not at a minimum"):
        _warn_if_poor(problem, x, not_minimum)
