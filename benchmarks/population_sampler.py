"""Benchmark: the population fit's sampler on FEMTO's six learning bearings (horizontal
RMS, exponential shape, femto_rul.py's blocks and settings): NUTS with the units' shares
moved by Metropolis-within-Gibbs from dispersed starts (the default) against NUTS alone
from the prior median (the sampler before 2026-12-25), in the same run. Per sampler and
seed: seconds (compilation included), the hyper-parameters' worst r-hat and fewest
effective draws, the model's mean log density per chain in common coordinates (the
constrained values, no Jacobian), and each unit's mean share per chain.

    python benchmarks/population_sampler.py --json benchmarks/results/population_sampler.json
"""

import argparse
import json
import pathlib
import sys
import time
import warnings


sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _common import pin_cores, write_json  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--draws", type=int, default=500, help="draws and warm-up per chain")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--cores", type=int, default=0, help="0: all (as femto_rul.py runs)")
    args = ap.parse_args(argv)
    pin_cores(args.cores)
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np
    from numpyro.infer.util import log_density

    import jaxbearing as jb
    from jaxbearing.prognosis._population import population_model
    from jaxbearing.prognosis._two_stage import pad_histories

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "experiments"))
    import femto_rul

    learning, _ = jb.femto_split(jb.load_femto_features(femto_rul.DEFAULT_CSV))
    series = [femto_rul.indicator(c) for c in learning.values()]
    ts, hs = [t for t, _ in series], [h for _, h in series]
    conditions = [femto_rul.condition_of(c) for c in learning.values()]
    labels = tuple(dict.fromkeys(conditions))
    model_args = (*(jnp.asarray(a) for a in pad_histories(series)),  # as fit_population
                  jnp.asarray([t[-1] for t in ts]),
                  jnp.asarray([labels.index(c) for c in conditions]), len(labels))
    model_kw = {"propagation": jb.Propagation(),
                "smoothing": float(np.median(np.concatenate([np.diff(t) for t in ts]))) / 2,
                "median_life": float(np.median([t[-1] for t in ts]))}
    density = jax.jit(jax.vmap(lambda p: log_density(population_model, model_args, model_kw,
                                                     p)[0]))
    rows = []
    for seed in args.seeds:
        for name, sampler in femto_rul.SAMPLERS.items():
            t0 = time.perf_counter()
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", RuntimeWarning)
                pop = jb.fit_population(ts, hs, conditions, key=jax.random.key(seed),
                                        units=list(learning), num_samples=args.draws,
                                        num_warmup=args.draws, num_chains=4,
                                        max_tree_depth=8, **sampler)
            seconds = time.perf_counter() - t0
            sites = {s: jnp.asarray(v) for s, v in pop.samples.items()
                     if s not in ("onset", "duration", "rise", "noise", "m")}
            lp = np.asarray(density(sites)).reshape(4, -1)
            rows.append({
                "sampler": name, **sampler, "seed": seed, "seconds": seconds,
                "max_r_hat": max(v["r_hat"] for v in pop.summary.values()),
                "min_n_eff": min(v["n_eff"] for v in pop.summary.values()),
                "log_density_per_chain": lp.mean(axis=1).tolist(),
                "share_per_chain": {u: pop.samples["share"][:, i].reshape(4, -1).mean(axis=1)
                                    .tolist() for i, u in enumerate(pop.units)},
                "notes": [str(w.message) for w in caught],
            })
            print(json.dumps({k: v for k, v in rows[-1].items() if k != "share_per_chain"}),
                  flush=True)
            jax.clear_caches()
    summary = {"draws": args.draws, "warmup": args.draws, "chains": 4, "rows": rows,
               "cores": args.cores, "jax": jax.__version__, "backend": jax.default_backend()}
    write_json(args.json, summary)


if __name__ == "__main__":
    main()
