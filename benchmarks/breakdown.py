"""Benchmark: where a particle-step of `simulate_batch` goes, float64 and float32.

Three measurements at batch 64, every parameter batched (`_common.every_parameter`), CWRU
6205 with an outer-race spall, one core:

- the vector field alone, per member and evaluation: the field `simulate_batch` builds
  (batch-last), evaluated in a `fori_loop`, the difference of 40 000 and 10 000
  evaluations (so the set-up and the launch cancel), with and without slip and spall;
- diffrax's loop with the recording (`UnrolledTsit5` on a `StepTo` grid, the
  accelerometer saved at every step) around a trivial linear field of the same shape;
- the set-up: the slip tables alone, and a 16-sample `simulate_batch` run.

    python benchmarks/breakdown.py --json benchmarks/results/breakdown.json
"""

import argparse
import dataclasses
import pathlib
import platform
import sys
import time


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import every_parameter, member, pin_cores, write_json  # noqa: E402


def best_of(run, *inputs, repeats=3):
    run(*inputs).block_until_ready()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(*inputs).block_until_ready()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--cores", type=int, default=1)
    args = ap.parse_args(argv)
    pin_cores(args.cores)

    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    import jaxbearing as jb
    from jaxbearing.dynamics import _simulate as S
    from jaxbearing.dynamics._operating import PiecewiseLinear
    from jaxbearing.dynamics._solver import UnrolledTsit5
    from jaxbearing.dynamics._vector_field import to_deviations

    B, fs = args.batch, 48_000.0
    geometry = jb.get_bearing("cwru-6205-de")
    model = jb.BearingModel.default(geometry, faults=(jb.OuterRaceFault(0.05, 5e-6),))
    sweep = {k: jnp.asarray(v) for k, v in every_parameter(B, 1797.0 / 60).items()}
    keys = jax.random.split(jax.random.key(0), B)
    out = {"evaluation_ns": {}, "loop_ns_per_particle_step": {}, "setup_ms": {}}

    def batch_field(slip: bool, spall: bool):
        p = dict(sweep) if slip else dict(sweep, slip=jnp.zeros(B))
        models, ops = jax.vmap(lambda q: member(q, model))(p)
        if not spall:
            models = dataclasses.replace(models, faults=())
        field, y0, *_ = jax.vmap(S._setup, in_axes=(0, 0, 0, 0, None, None))(
            models, ops, keys, jnp.zeros(B), None, jb.SimulationConfig())
        arrays, static = eqx.partition(field, eqx.is_array)
        arrays, y0 = S._batch_last((arrays, y0))
        f = eqx.combine(arrays, static)
        prof = (f.operating.speed_hz, f.operating.load_n)
        f = eqx.tree_at(lambda f: (f.operating.speed_hz, f.operating.load_n), f, tuple(
            PiecewiseLinear.columns(q.times, q.values, q.name) for q in prof))
        if not slip:
            f = dataclasses.replace(f, slip=None)
        return f, y0

    for name, slip, spall in (("full", True, True), ("no slip", False, True),
                              ("no spall", True, False), ("neither", False, False)):
        f64, y0 = batch_field(slip, spall)
        for dtype in ("float64", "float32"):
            f, y = f64, y0
            if dtype == "float32":
                f = f64.in_deviations(y0[:5]).astype(jnp.float32)
                y = to_deviations(y0, y0[:5]).astype(jnp.float32)
            eps = jnp.asarray(1e-12, y.dtype)

            def loop(n, y, f=f, eps=eps):
                return jax.lax.fori_loop(0, n, lambda i, y: y + eps * f(i * 1e-6, y), y)

            run = jax.jit(loop, static_argnums=0)
            t10, t40 = best_of(run, 10_000, y), best_of(run, 40_000, y)
            ns = (t40 - t10) / 30_000 / B * 1e9
            out["evaluation_ns"][f"{name}, {dtype}"] = ns
            print(f"evaluation, {name:9s} {dtype}: {ns:6.1f} ns per member", flush=True)

    n = 10_080
    for dtype in ("float64", "float32"):
        dt = jnp.dtype(dtype)

        def trivial(t, y, args):
            return -1e3 * y

        @jax.jit
        def solve(y0, dt=dt):
            grid = jnp.arange(n + 1, dtype=dt)
            subs = [diffrax.SubSaveAt(t0=True, steps=True, fn=lambda t, y, a: (
                y[4] - y[3], jnp.max(jnp.abs(y[:5]), axis=0)))]
            sol = diffrax.diffeqsolve(
                diffrax.ODETerm(trivial), UnrolledTsit5(), t0=grid[0], t1=grid[-1],
                dt0=None, y0=y0, saveat=diffrax.SaveAt(subs=subs),
                stepsize_controller=diffrax.StepTo(ts=grid), max_steps=n, throw=False)
            return sol.ys[0][0]

        ns = best_of(solve, jnp.ones((10, B), dt)) / n / B * 1e9
        out["loop_ns_per_particle_step"][dtype] = ns
        print(f"loop with recording, {dtype}: {ns:.1f} ns per particle-step", flush=True)

    draw = jax.jit(jax.vmap(lambda k: jb.SlipTable.draw(geometry.n_balls, key=k).xi))
    out["setup_ms"]["slip tables"] = best_of(draw, keys, repeats=5) * 1e3
    models, ops = jax.vmap(lambda q: member(q, model))(sweep)
    for dtype in ("float64", "float32"):
        cfg = jb.SimulationConfig(dtype=dtype)
        run = jax.jit(lambda m, o, k, cfg=cfg: jb.simulate_batch(
            m, o, duration=16 / fs, fs=fs, key=k, config=cfg).acceleration)
        out["setup_ms"][f"16-sample run, {dtype}"] = best_of(run, models, ops, keys,
                                                             repeats=5) * 1e3
    for k, v in out["setup_ms"].items():
        print(f"set-up, {k}: {v:.1f} ms", flush=True)
    out.update(batch=B, cores=args.cores, machine={
        "python": platform.python_version(), "jax": jax.__version__,
        "processor": platform.processor()})
    write_json(args.json, out)


if __name__ == "__main__":
    main()
