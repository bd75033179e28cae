"""Benchmark: identification of one CWRU record at the defaults, where the time goes, and
the refinement against SciPy's Levenberg-Marquardt.

- jaxbearing: `jaxbearing identify`'s defaults on the shipped CWRU outer-race excerpt
  (OR007@6, 0 hp, 12 kHz): a 25-particle swarm for 20 iterations, 10 Levenberg-Marquardt
  steps (forward-mode Jacobians through diffrax) from each of 3 starts, then the
  Gauss-Newton identifiability; 0.2 s simulated per evaluation. Wall time per phase.
- the share spent simulating: the same batch of 25 simulations alone (`vmap(simulate)`,
  no loss) against one vmapped swarm batch of losses, and one forward-mode linearisation
  of the simulation alone against one of the residuals; and the swarm's batch of losses
  through `IdentificationProblem.batch_loss` (one `simulate_batch`, what the swarm runs
  over a mesh) against the vmapped one (what it runs on one device).
- peer: `scipy.optimize.least_squares(method="lm")` (MINPACK, finite-difference Jacobian:
  one simulation per parameter and step) on the same residuals from the same start, with
  the same number of Jacobians (`max_nfev = (p + 1) * steps`): wall time and final loss,
  both compiled before timing.

    python benchmarks/identify_record.py --json benchmarks/results/identify_record.json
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
    ap.add_argument("--particles", type=int, default=25)
    ap.add_argument("--iterations", type=int, default=20)
    ap.add_argument("--refine-steps", type=int, default=10)
    ap.add_argument("--starts", type=int, default=3)
    ap.add_argument("--duration", type=float, default=0.2)
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    import dataclasses
    import os

    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    import numpy as np
    from scipy.optimize import least_squares

    jax.config.update("jax_enable_x64", True)
    import jaxbearing as jb
    from jaxbearing.identification import _identify

    rec = jb.example_recording("outer")
    fs, rpm = rec.fs, rec.rpm
    geometry = jb.get_bearing(rec.bearing)
    measured = rec.signal
    diag = jb.diagnose(measured, fs, rpm / 60, geometry)
    template = jb.BearingModel(geometry, jb.ModelParameters.for_bearing(geometry),
                               (jb.OuterRaceFault(width=0.02, depth=5e-6),), jb.Smoothing(0.05))
    op = jb.OperatingConditions.from_rpm(rpm)
    problem = jb.make_problem(template, op, measured, fs, band=diag.band_hz,
                              target_hz=float(geometry.bpfo(rpm / 60)),
                              duration=args.duration, key=jax.random.key(1))
    p = len(problem.names)

    # --- the whole identification, phase by phase (compilation included, as a user
    # meets it)
    t0 = time.perf_counter()
    sol = jb.run_pso(problem.loss, np.asarray(problem.lower), np.asarray(problem.upper),
                     key=jax.random.key(0), n_iterations=args.iterations,
                     swarm=jb.ParticleSwarm(n_particles=args.particles),
                     log_scale=np.asarray(problem.log_scale))
    t_swarm = time.perf_counter() - t0
    starts = _identify.refine_starts(problem, sol, args.starts)
    t0 = time.perf_counter()
    refined = [jb.refine(problem, s, steps=args.refine_steps) for s in starts]
    t_refine = time.perf_counter() - t0
    x_best, loss_best = min(((r[0], r[1]) for r in refined), key=lambda r: r[1])
    t0 = time.perf_counter()
    unc = jb.uncertainty(problem, x_best)
    t_unc = time.perf_counter() - t0
    total = t_swarm + t_refine + t_unc

    # --- the share spent simulating (compiled, best of 3)
    to_x, to_u = problem.search_coordinates()
    xs = jax.vmap(to_x)(jnp.asarray(np.asarray(sol.state.best_u)))

    @eqx.filter_jit
    def batch_loss(xs):
        return jax.vmap(problem.loss)(xs)

    @eqx.filter_jit
    def batch_simulate(xs):
        return jax.vmap(lambda x: problem.simulate_at(x).acceleration)(xs)

    forward = dataclasses.replace(problem.config, adjoint=diffrax.ForwardMode())
    z0 = jnp.asarray(x_best)

    @eqx.filter_jit
    def lin_residuals(x):
        r, jvp = jax.linearize(lambda v: problem.residuals(v, forward), x)
        return r, jax.vmap(jvp, out_axes=1)(jnp.eye(p))

    @eqx.filter_jit
    def lin_simulate(x):
        a, jvp = jax.linearize(lambda v: problem.simulate_at(v, forward).acceleration, x)
        return a, jax.vmap(jvp, out_axes=1)(jnp.eye(p))

    def best_of(fn, arg, k=3):
        jax.block_until_ready(fn(arg))
        times = []
        for _ in range(k):
            t = time.perf_counter()
            jax.block_until_ready(fn(arg))
            times.append(time.perf_counter() - t)
        return min(times)

    t_batch_loss = best_of(batch_loss, xs)
    t_swarm_batch = best_of(eqx.filter_jit(problem.batch_loss), xs)  # the swarm over a mesh
    t_batch_sim = best_of(batch_simulate, xs)
    t_lin_res = best_of(lin_residuals, z0)
    t_lin_sim = best_of(lin_simulate, z0)
    t_primal = best_of(eqx.filter_jit(problem.loss), z0)

    # --- the first start's refinement again, compiled, for the comparison with SciPy
    t0 = time.perf_counter()
    ours = jb.refine(problem, starts[0], steps=args.refine_steps)
    t_lm_warm = time.perf_counter() - t0

    # --- peer: MINPACK Levenberg-Marquardt, finite-difference Jacobian, same start
    to_xb, to_zb = _identify._box_coordinates(problem)
    residual_z = eqx.filter_jit(lambda z: problem.residuals(to_xb(jnp.clip(z, 0.0, 1.0))))
    z_start = np.asarray(jnp.clip(to_zb(starts[0]), 0.0, 1.0))
    residual_z(jnp.asarray(z_start)).block_until_ready()
    t0 = time.perf_counter()
    peer = least_squares(lambda z: np.nan_to_num(np.asarray(residual_z(jnp.asarray(z))),
                                                 nan=1e3),
                         z_start, method="lm", max_nfev=(p + 1) * args.refine_steps)
    t_peer = time.perf_counter() - t0
    summary = {
        "record": "jaxbearing example 'outer' (CWRU OR007@6, 0 hp, 12 kHz)",
        "cores": args.cores, "os_cpu_count": os.cpu_count(),
        "sizes": {"particles": args.particles, "iterations": args.iterations,
                  "refine_steps": args.refine_steps, "starts": len(starts),
                  "duration_s": args.duration, "parameters": p},
        "wall_s": {"swarm": t_swarm, "refine": t_refine, "uncertainty": t_unc,
                   "total": total},
        "loss": {"swarm": float(sol.value), "refined": float(loss_best)},
        "resonance_hz": unc.derived["resonance_hz"],
        "simulation_share": {
            "swarm_batch_loss_s": t_batch_loss, "swarm_batch_simulate_s": t_batch_sim,
            "swarm_batch_loss_simulate_batch_s": t_swarm_batch,
            "swarm_batch_vmap_over_simulate_batch": t_batch_loss / t_swarm_batch,
            "swarm_share": t_batch_sim / t_batch_loss,
            "linearise_residuals_s": t_lin_res, "linearise_simulate_s": t_lin_sim,
            "refine_share": t_lin_sim / t_lin_res, "primal_loss_s": t_primal,
            "jacobian_over_primal": t_lin_res / t_primal},
        "peer_scipy_lm": {"wall_s": t_peer, "evaluations": int(peer.nfev),
                          "loss": float(np.sum(peer.fun**2)),
                          "start_loss": float(np.sum(np.asarray(
                              residual_z(jnp.asarray(z_start)))**2))},
        "jaxbearing_lm_first_start": {"loss": float(ours[1]), "accepted_steps": ours[2],
                                      "trials": int(len(ours[3])), "wall_s": t_lm_warm},
    }
    summary["ratios"] = {
        "scipy_lm_wall / jaxbearing_lm_wall (same start, same Jacobian count)":
            t_peer / t_lm_warm,
        "swarm batch: vmap(loss) / batch_loss (simulate_batch)": t_batch_loss / t_swarm_batch}
    print(f"identification: {total:.0f} s (swarm {t_swarm:.0f}, refine {t_refine:.0f}, "
          f"uncertainty {t_unc:.0f}); simulating: {100 * t_batch_sim / t_batch_loss:.0f} % "
          f"of a swarm iteration, {100 * t_lin_sim / t_lin_res:.0f} % of a linearisation")
    print(f"a swarm batch of {args.particles} losses: {t_batch_loss:.2f} s vmapped, "
          f"{t_swarm_batch:.2f} s as one simulate_batch ({t_batch_loss / t_swarm_batch:.2f}x)")
    print(f"refinement from the swarm's best: jaxbearing LM loss {ours[1]:.4g} in "
          f"{t_lm_warm:.0f} s; SciPy LM {np.sum(peer.fun**2):.4g} in "
          f"{t_peer:.0f} s ({peer.nfev} evaluations)")
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
