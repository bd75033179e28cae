"""Benchmark: simulated particle-steps per second of the 5-DOF model.

jaxbearing (`simulate` under `jax.vmap`, and `simulate_batch`; Tsit5 on a fixed grid)
against peers measured in the same run on the same model, step and tableau. Three jax
rows: `jax` batches only `kr` (the ball angles, spall windows and slip are then the same
for every particle and are computed once for the batch), `jax-all` batches every
parameter (speed, load, kr, kb, clearance, slip, spall width and depth, PRNG key), as a
swarm or a sweep does, and `jax-batch` is the same batch through `simulate_batch` (one
ODE of shape (10, batch)):

- `scipy`: `scipy.integrate.solve_ivp(method="RK45", max_step=dt)` on a NumPy vector field
  (`reference_model.rhs_numpy`), one particle after another: what a Python user writes.
- `numba`: a compiled fixed-step Tsit5 loop (`reference_model.rk_fixed` + `rhs`), one
  particle after another: the near-limit CPU reference.

All run on one core (`--cores 1`, via sched_setaffinity before JAX starts), so the ratios
are per core.

    python benchmarks/simulate.py --json benchmarks/results/simulate.json
"""

import argparse
import os
import pathlib
import platform
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import every_parameter, member, pin_cores, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 64, 256])
    ap.add_argument("--duration", type=float, default=0.01, help="simulated s (jax, numba)")
    ap.add_argument("--scipy-steps", type=int, default=2000, help="steps per scipy particle")
    ap.add_argument("--cores", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--prefer-vector-width", type=int, default=None,
                    help="XLA:CPU's preferred vector width in bits (e.g. 512 on AVX-512; "
                         "sets --xla_cpu_prefer_vector_width before JAX starts)")
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    if args.prefer_vector_width:
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " "
                                   f"--xla_cpu_prefer_vector_width={args.prefer_vector_width}")

    import jax

    jax.config.update("jax_enable_x64", True)
    import dataclasses

    import numpy as np

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
    import reference_model as ref

    import jaxbearing as jb

    fs, rpm = 48_000.0, 1797.0
    fr = rpm / 60
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    operating = jb.OperatingConditions.constant(fr, 1000.0)
    config = jb.SimulationConfig()
    key = jax.random.key(0)
    q = int(np.ceil(1.0 / (fs * config.dt_max) - 1e-9))
    dt = 1.0 / (fs * q)
    n_steps = round(args.duration * fs) * q
    evals_per_step = 6  # Tsit5 with FSAL, all implementations
    results = []

    def record(impl, batch, steps, seconds, compile_s, evals=None):
        results.append({
            "impl": impl, "batch": batch, "steps_per_particle": steps,
            "wall_s": seconds,
            "particle_steps_per_s": batch * steps / seconds,
            "rhs_evaluations_per_s": (evals if evals is not None
                                      else batch * steps * evals_per_step) / seconds,
            "compile_s": compile_s,
        })
        r = results[-1]
        print(f"{impl:6s} batch {batch:4d}: {r['particle_steps_per_s']:.3e} particle-steps/s"
              f"  compile {compile_s:.2f} s", flush=True)

    # --- jax
    def timed(run, *inputs):
        t0 = time.perf_counter()
        run(*inputs).block_until_ready()
        first = time.perf_counter() - t0
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            run(*inputs).block_until_ready()
            times.append(time.perf_counter() - t0)
        return min(times), first - min(times)

    for batch in args.batches:
        # Only kr batched: the ball angles, spall windows and slip depend on time alone and
        # are computed once for the whole batch (the flattering case, kept for comparison).
        kr = jax.numpy.linspace(4.5e9, 5.5e9, batch)

        def one(kr_i):
            m = dataclasses.replace(model, params=dataclasses.replace(model.params, kr=kr_i))
            return jb.simulate(m, operating, duration=args.duration, fs=fs, key=key,
                               config=config).acceleration

        best, compile_s = timed(jax.jit(jax.vmap(one)), kr)
        record("jax", batch, n_steps, best, compile_s)

        # Every parameter batched, as in a swarm or a sweep: each particle its own speed,
        # load, stiffnesses, clearance, slip, spall size and PRNG key.
        sweep = {k: jax.numpy.asarray(v) for k, v in every_parameter(batch, fr).items()}
        keys = jax.random.split(key, batch)

        def each(p, k):
            m, op = member(p, model)
            return jb.simulate(m, op, duration=args.duration, fs=fs, key=k,
                               config=config).acceleration

        best, compile_s = timed(jax.jit(jax.vmap(each)), sweep, keys)
        record("jax-all", batch, n_steps, best, compile_s)

        # The same batch through simulate_batch: one ODE whose states are (10, batch); then
        # in float32 (SimulationConfig(dtype="float32"): the per-ball arithmetic in
        # float32, the kinematics and the set-up in float64).
        def through_batch(config):
            def batched(p, k):
                m, op = jax.vmap(lambda p: member(p, model))(p)
                return jb.simulate_batch(m, op, duration=args.duration, fs=fs, key=k,
                                         config=config).acceleration

            return jax.jit(batched)

        for impl, cfg in (("jax-batch", config),
                          ("jax-batch-f32", jb.SimulationConfig(dtype="float32"))):
            best, compile_s = timed(through_batch(cfg), sweep, keys)
            record(impl, batch, n_steps, best, compile_s)

    slip = jb.SlipTable.draw(geometry.n_balls, key=jax.random.split(key)[0])
    k = ref.pack(model, fr, 1000.0, np.asarray(slip.xi))
    a, b, c = ref.tsit5_tableau()

    # --- numba
    try:
        import numba
    except ImportError:
        numba = None
        print("numba not installed: skipping its reference")
    if numba is not None:
        ref._smoothstep = numba.njit(ref._smoothstep)  # globals resolved when rhs compiles
        ref._smooth_positive = numba.njit(ref._smooth_positive)
        rhs_nb = numba.njit(ref.rhs)
        rk_nb = numba.njit(cache=False)(ref.rk_fixed)
        t0 = time.perf_counter()
        rk_nb(rhs_nb, ref.static_state(k), k, dt, 10, a, b, c)
        compile_s = time.perf_counter() - t0
        for batch in args.batches:
            t0 = time.perf_counter()
            for i in range(batch):
                kk = k.copy()
                kk[5] = 4.5e9 + 1e9 * i / max(batch - 1, 1)
                rk_nb(rhs_nb, ref.static_state(kk), kk, dt, n_steps, a, b, c)
            record("numba", batch, n_steps, time.perf_counter() - t0, compile_s)

    # --- scipy
    from scipy.integrate import solve_ivp

    scipy_batches = [bb for bb in args.batches if bb <= 64]
    for batch in scipy_batches:
        steps = args.scipy_steps if batch == 1 else max(args.scipy_steps // 8, 100)
        nfev = 0
        t0 = time.perf_counter()
        for i in range(batch):
            kk = k.copy()
            kk[5] = 4.5e9 + 1e9 * i / max(batch - 1, 1)
            sol = solve_ivp(ref.rhs_numpy, (0.0, steps * dt), ref.static_state(kk),
                            method="RK45",
                            max_step=dt, first_step=dt, rtol=1e-6, atol=1e-12, args=(kk,))
            nfev += sol.nfev
            taken = len(sol.t) - 1
        seconds = time.perf_counter() - t0
        record("scipy", batch, taken, seconds, 0.0, evals=nfev)

    summary = {
        "results": results,
        "scheme": "Tsit5 (5th order, 6 RHS evaluations per step), fixed step; scipy: RK45 "
                  "with max_step = dt",
        "dt": dt,
        "model": "cwru-6205-de, outer-race spall, 1797 rpm, 1000 N, smoothed switches, slip",
        "cores": args.cores,
        "machine": {"python": platform.python_version(), "processor": platform.processor(),
                    "cpu_count": os.cpu_count(), "jax": jax.__version__,
                    "numba": getattr(numba, "__version__", None),
                    "xla_flags": os.environ.get("XLA_FLAGS", "")},
    }
    by = {(r["impl"], r["batch"]): r["particle_steps_per_s"] for r in results}
    summary["ratios"] = {
        f"{impl}/{peer} at batch {bb}": by[(impl, bb)] / by[(peer, bb)]
        for impl in ("jax", "jax-all", "jax-batch", "jax-batch-f32")
        for peer in ("scipy", "numba")
        for bb in args.batches if (peer, bb) in by and (impl, bb) in by
    }
    summary["ratios"].update({
        f"jax-batch/jax-all at batch {bb}": by[("jax-batch", bb)] / by[("jax-all", bb)]
        for bb in args.batches if ("jax-batch", bb) in by and ("jax-all", bb) in by})
    summary["ratios"].update({
        f"jax-batch-f32/jax-batch at batch {bb}": by[("jax-batch-f32", bb)]
        / by[("jax-batch", bb)] for bb in args.batches if ("jax-batch-f32", bb) in by})
    for name, ratio in summary["ratios"].items():
        print(f"{name}: {ratio:.2f}x")
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
