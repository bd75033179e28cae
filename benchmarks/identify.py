"""Benchmark: time per particle-swarm iteration, and the cost of a gradient.

- jaxbearing: `run_pso` on `IdentificationProblem.loss` (every particle's simulation
  in one vmapped call), at 25 and 256 particles.
- peer: pyswarms `GlobalBestPSO` driving the same objective through the NumPy/SciPy
  simulator (`solve_ivp` RK45, `max_step = dt`, `reference_model.rhs_numpy`), with the
  same anti-alias filter and features, measured in the same run.
- the cost of one gradient of the objective (reverse mode through diffrax) and of the
  residuals' Jacobian (forward mode, `diffrax.ForwardMode`, one tangent per parameter,
  as Levenberg-Marquardt and the Fisher information use it) relative to one forward
  evaluation.

Each evaluation simulates `--duration` s (short, so that the SciPy peer finishes). One core.

    python benchmarks/identify.py --json benchmarks/results/identify.json
"""

import argparse
import pathlib
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import pin_cores, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--particles", type=int, nargs="+", default=[25, 256])
    ap.add_argument("--duration", type=float, default=0.01)
    ap.add_argument("--grad-duration", type=float, default=0.2)
    ap.add_argument("--cores", type=int, default=1)
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    import dataclasses

    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    import numpy as np
    import optimistix as optx
    from scipy.integrate import solve_ivp

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    import reference_model as ref

    import jaxbearing as jb

    fs, rpm = 12_000.0, 1797.0
    g = jb.get_bearing("cwru-6205-de")
    op = jb.OperatingConditions.from_rpm(rpm)
    truth = jb.BearingModel(g, jb.ModelParameters.for_bearing(g).with_resonance(3500.0),
                            (jb.OuterRaceFault(0.02, 3e-6),), jb.Smoothing(0.05))
    measured = jb.simulate(truth, op, duration=0.5, fs=fs, key=jax.random.key(1),
                           config=jb.SimulationConfig(dt_max=4e-6)).acceleration_g
    template = dataclasses.replace(truth, faults=(jb.OuterRaceFault(0.02, 5e-6),))

    def problem_for(duration, nperseg):
        return jb.make_problem(template, op, measured, fs, band=(2500.0, 4500.0),
                               target_hz=float(g.bpfo(rpm / 60)), duration=duration,
                               key=jax.random.key(0), nperseg=nperseg)

    problem = problem_for(args.duration, 64)
    lower, upper = np.asarray(problem.lower), np.asarray(problem.upper)
    log = np.asarray(problem.log_scale)
    results = []

    # --- jaxbearing: one iteration = one vmapped batch of simulations
    for n in args.particles:
        swarm = jb.ParticleSwarm(n_particles=n)
        t0 = time.perf_counter()
        jb.run_pso(problem.loss, lower, upper, key=jax.random.key(0), n_iterations=1,
                   swarm=swarm, log_scale=log)
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        sol = jb.run_pso(problem.loss, lower, upper, key=jax.random.key(0),
                         n_iterations=3, swarm=swarm, log_scale=log)
        jax.block_until_ready(sol.value)
        total = time.perf_counter() - t0
        per_iteration = total / 4  # initial population + 3 iterations
        results.append({"impl": "jax", "particles": n, "s_per_iteration": per_iteration,
                        "compile_s": max(first - 2 * per_iteration, 0.0)})
        print(f"jax      {n:4d} particles: {per_iteration:.3f} s/iteration", flush=True)

    # --- pyswarms through the SciPy simulator, same objective
    try:
        import pyswarms
    except ImportError:
        pyswarms = None
        print("pyswarms not installed: skipping the peer")
    if pyswarms is not None:
        slip = jb.SlipTable.draw(g.n_balls, key=jax.random.split(problem.key)[0])
        q = int(np.ceil(1 / (fs * problem.config.dt_max) - 1e-9))
        dt = 1 / (fs * q)
        n_out = round(args.duration * fs)
        n_steps = n_out * q
        taps = jb.dynamics._antialias.lowpass_taps(q)
        target = problem.target
        noise_draw = np.random.default_rng(0).normal(size=round(args.duration * fs))

        def numpy_loss(x):
            model = problem.model_at(jnp.asarray(x))
            k = ref.pack(model, rpm / 60, 1000.0, np.asarray(slip.xi))
            q0, res = jb.static_equilibrium(model, op, 0.0, slip, throw=False)
            if res != optx.RESULTS.successful:
                return 1e6  # the same penalty jaxbearing gives a failed particle
            y0 = np.concatenate([np.asarray(q0), np.zeros(5)])
            t_eval = np.arange(n_steps) * dt
            sol = solve_ivp(ref.rhs_numpy, (0.0, t_eval[-1]), y0, method="RK45",
                            max_step=dt, first_step=dt, rtol=1e-6, atol=1e-12,
                            t_eval=t_eval, args=(k,))
            if not sol.success:
                return 1e6
            y = sol.y
            accel = (-k[9] * (y[9] - y[8]) - k[5] * (y[4] - y[3])) / k[2]
            out = np.convolve(accel, taps, mode="same")[::q][:n_out]
            # The sensor-noise parameter, as jaxbearing adds it (m/s^2; another draw).
            out = out + float(problem.noise_at(jnp.asarray(x))) * noise_draw
            return float(jb.spectral_loss(jnp.asarray(out / jb.G), target))

        def swarm_objective(xs):  # pyswarms passes the whole swarm (n, d)
            return np.array([numpy_loss(np.where(log, 10.0**row, row)) for row in xs])

        lo_u = np.where(log, np.log10(np.where(log, lower, 1.0)), lower)
        hi_u = np.where(log, np.log10(np.where(log, upper, 1.0)), upper)
        for n in args.particles:
            opt = pyswarms.single.GlobalBestPSO(
                n_particles=n, dimensions=lower.size, bounds=(lo_u, hi_u),
                options={"c1": 3.0, "c2": 2.0, "w": 0.8},
                velocity_clamp=(-0.06 * (hi_u - lo_u).max(), 0.06 * (hi_u - lo_u).max()))
            t0 = time.perf_counter()
            opt.optimize(swarm_objective, iters=1, verbose=False)
            per_iteration = time.perf_counter() - t0
            results.append({"impl": "pyswarms+scipy", "particles": n,
                            "s_per_iteration": per_iteration, "compile_s": 0.0})
            print(f"pyswarms {n:4d} particles: {per_iteration:.3f} s/iteration", flush=True)

    # --- gradient cost against one forward evaluation
    gp = problem_for(args.grad_duration, None)
    x0 = jnp.asarray([(lo + hi) / 2 if not lg else np.sqrt(lo * hi)
                      for lo, hi, lg in zip(gp.lower, gp.upper, gp.log_scale)])
    fwd = eqx.filter_jit(gp.loss)
    grad = eqx.filter_jit(jax.grad(gp.loss))
    forward_mode = dataclasses.replace(gp.config, adjoint=diffrax.ForwardMode())

    @eqx.filter_jit
    def jacobian(x):
        r, jvp = jax.linearize(lambda v: gp.residuals(v, forward_mode), x)
        return r, jax.vmap(jvp, out_axes=1)(jnp.eye(x.shape[0]))

    fwd(x0).block_until_ready()
    grad(x0).block_until_ready()
    jax.block_until_ready(jacobian(x0))

    def best_of(fn, k=3):
        times = []
        for _ in range(k):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(x0))
            times.append(time.perf_counter() - t0)
        return min(times)

    t_fwd, t_grad, t_jac = best_of(fwd), best_of(grad), best_of(jacobian)
    summary = {"results": results, "duration_s": args.duration, "fs": fs,
               "gradient": {"duration_s": args.grad_duration, "forward_s": t_fwd,
                            "gradient_s": t_grad, "ratio": t_grad / t_fwd,
                            "jacobian_forward_mode_s": t_jac,
                            "jacobian_ratio": t_jac / t_fwd,
                            "parameters": len(gp.names)},
               "cores": args.cores}
    by = {(r["impl"], r["particles"]): r["s_per_iteration"] for r in results}
    summary["ratios"] = {f"pyswarms/jax at {n} particles": by[("pyswarms+scipy", n)] /
                         by[("jax", n)] for n in args.particles if ("pyswarms+scipy", n) in by}
    print(f"gradient/forward: {t_grad / t_fwd:.2f} ({t_grad:.2f} s vs {t_fwd:.2f} s); "
          f"forward-mode Jacobian/forward: {t_jac / t_fwd:.2f}")
    for k, v in summary["ratios"].items():
        print(f"{k}: {v:.1f}x")
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
