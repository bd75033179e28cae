r"""The two-stage posterior of many units in one program: NUTS chains of every unit
vectorised together.

`run_two_stage` compiles a sampler per unit (each data length is a new program) and
runs its chains; a fleet of bearings, or a coverage study over hundreds of synthetic
histories, pays that compilation once per unit. Here the units' histories are padded to
one length with a mask, each unit's prior, "now" and smoothing become arrays, and
NumPyro's functional NUTS (`numpyro.infer.hmc.hmc` with a `potential_fn_gen`) runs
`units x chains` independent chains under one `jax.vmap`, as NumPyro's own
`chain_method="vectorized"` does for the chains of one unit. Each chain adapts its own
step size and dense mass matrix; the chains are independent, so a unit's posterior is
the one `run_two_stage` samples (the padding is masked out exactly).

NumPyro's `MCMC` runs one model on one data set; vmapping it over data sets is what it
lacks, and this file adds that (about 60 lines around NumPyro's own kernel), with
an optional grid move of each unit's onset after every NUTS transition (`onset_cells`).
"""

import jax
import jax.numpy as jnp
import numpy as np
from numpyro.infer.hmc import hmc
from numpyro.infer.util import log_density

from .._checks import check_cells, check_key, check_nuts_settings
from ._grid_move import grid_independence_step
from ._two_stage import (
    Propagation,
    TwoStagePosterior,
    TwoStagePrior,
    _check_series,
    check_now_fraction,
    check_scales,
    pad_histories,
    resolve_propagation,
    summarise,
    unit_model,
)


ONSET_RANGE_SD = 6.0  # the onset move covers the prior's log onset +- 6 sd (2e-9 outside)


def check_onset_cells(cells) -> None:
    """`onset_cells`: None (no onset move) or an integer >= 8."""
    check_cells("onset_cells", cells, 8, "fewer cells miss the onset's modes")


def run_two_stage_batch(ts, hs, *, prior, key, propagation: Propagation | None = None,
                        nows=None, alive: bool = True, num_samples: int = 1000,
                        num_warmup: int = 1000, num_chains: int = 4, smoothing=None,
                        target_accept: float = 0.99, max_tree_depth: int = 10,
                        now_fraction: tuple[float, float] | None = None,
                        chunk: int | None = None,
                        onset_cells: int | None = None) -> list[TwoStagePosterior]:
    """`run_two_stage` for many units at once.

    - `ts`, `hs`: sequences of each unit's times and indicator (lengths may differ).
    - `prior`: one `TwoStagePrior` for all, or one per unit (same coordinates).
    - `propagation`: one shape for all (default: the one the priors were drawn for,
      else exponential).
    - `nows`: each unit's "now", or one for all (default: each unit's last time).
    - `smoothing`: a number or one per unit (default: half each unit's median step).
    - `now_fraction`, `alive`, `target_accept`: as in `run_two_stage`, for every unit.
    - `chunk`: units per call of the program. Every chunk is padded to the longest
      history and to `chunk` units, so all share the program this call compiles. The
      chains of a chunk advance in lockstep, each NUTS step as long as its longest tree:
      on one CPU core (16 histories, 300 + 300 draws, 4 chains;
      `benchmarks/two_stage_batch.py`) a chunk of 1 took 1.1 s per unit, of 4 1.4 s, of
      16 2.1 s, against 9.9 s per unit for `run_two_stage`, which compiles for each. So
      the default is 1 on CPU, and every unit at once on an accelerator.

    - `onset_cells`: after each NUTS transition, move the onset (`log_onset`) by an
      independence Metropolis-Hastings step from its conditional density on that many
      cells of the prior's mean +- `ONSET_RANGE_SD` standard deviations
      (`grid_independence_step`), so that a chain can jump between an onset already
      passed and one still ahead, which NUTS, moving continuously, seldom does. None
      (default): NUTS alone, as before (the same draws, key for key).

    Chains start from independent prior draws, and every unit's keys are its own,
    whatever the chunk. Returns one `TwoStagePosterior` per unit, its `warnings` listing
    the NUTS diagnostics (not issued as warnings: a study over hundreds of units reads
    them from the results)."""
    ts, hs = list(ts), list(hs)
    if len(ts) != len(hs) or not ts:
        raise ValueError(f"ts and hs must be non-empty and of one length, got {len(ts)} "
                         f"and {len(hs)}")
    if any(np.ndim(v) != 1 for v in ts + hs):
        raise ValueError("ts and hs must be sequences of 1-D arrays, one per unit (for one "
                         "unit: [t], [h]; or use run_two_stage)")
    series = []
    for i, (t, h) in enumerate(zip(ts, hs)):
        try:
            series.append(_check_series(t, h))
        except ValueError as e:
            raise ValueError(f"unit {i}: {e}") from None
    n = len(series)
    check_key("key", key)
    if not jnp.issubdtype(key.dtype, jax.dtypes.prng_key):  # a legacy uint32 key
        key = jax.random.wrap_key_data(key)
    priors = [prior] * n if isinstance(prior, TwoStagePrior) else list(prior)
    if len(priors) != n or not all(isinstance(p, TwoStagePrior) for p in priors):
        raise ValueError(f"prior must be a TwoStagePrior, or one per unit ({n})")
    propagation = resolve_propagation(propagation, priors)
    check_nuts_settings(target_accept=target_accept, num_samples=num_samples,
                        num_warmup=num_warmup, num_chains=num_chains,
                        max_tree_depth=max_tree_depth)
    if nows is None:
        nows = [float(t[-1]) for t, _ in series]
    else:
        nows = [float(v) for v in np.atleast_1d(np.asarray(nows, dtype=float))]
        if len(nows) == 1 and n > 1:
            nows = nows * n  # one now for every unit
    if len(nows) != n:
        raise ValueError(f"nows must have one value per unit ({n}), or one for all, got "
                         f"{len(nows)}")
    for i, ((t, h), now, p) in enumerate(zip(series, nows, priors)):
        if not np.isfinite(now):
            raise ValueError(f"unit {i}: now must be finite, got {now:g}")
        if not now >= t[-1]:
            raise ValueError(f"unit {i}: now = {now:g} lies before its last observation "
                             f"({t[-1]:g})")
        check_scales(t, h, now, p, unit=f"unit {i}")
    if smoothing is None:
        w = [float(np.median(np.diff(t))) / 2 for t, _ in series]
    else:
        w = np.atleast_1d(np.asarray(smoothing, dtype=float))
        if w.shape not in ((1,), (n,)):
            raise ValueError(f"smoothing must be one number or one per unit ({n}), got "
                             f"{w.size} values")
        w = list(np.broadcast_to(w, (n,)))
    if not all(np.isfinite(v) and v > 0 for v in w):
        raise ValueError(f"smoothing must be finite and > 0, got {w}")
    now_fraction = check_now_fraction(now_fraction, alive)
    for name, v in (("num_samples", num_samples), ("num_warmup", num_warmup),
                    ("num_chains", num_chains)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if chunk is None:  # measured on CPU: one unit per chunk is fastest (see above)
        chunk = 1 if jax.default_backend() == "cpu" else n
    chunk = min(int(chunk), n)
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    check_onset_cells(onset_cells)

    names = propagation.names
    statics = {"names": names, "propagation": propagation, "now_fraction": now_fraction}

    def potential_fn_gen(t, y, mask, mean, tril, beta, w, now):
        def potential(params):
            logp, _ = log_density(unit_model, (t, y, mask, mean, tril, beta[0], beta[1]),
                                  {**statics, "smoothing": w,
                                   "alive_at": now if alive else None}, params)
            return -logp
        return potential

    init_kernel, sample_kernel = hmc(potential_fn_gen=potential_fn_gen, algo="NUTS")

    i_onset = names.index("log_onset")

    def move_onset(key, state, potential, lo, hi):
        """The onset's grid move (`onset_cells`) over `[lo, hi]`, the rest held."""
        z, beta = state.z["z"], state.z["beta"]

        def log_conditional(v):
            return -potential({"z": z.at[i_onset].set(v), "beta": beta})

        v = grid_independence_step(key, log_conditional, z[i_onset], lo, hi, onset_cells)
        new = {"z": z.at[i_onset].set(v), "beta": beta}
        energy, grad = jax.value_and_grad(potential)(new)
        return state._replace(z=new, z_grad=grad, potential_energy=energy)

    def chain(key, init, args):
        if onset_cells is not None:  # the moves' keys apart; without them, as before
            key, k_moves = jax.random.split(key)
            potential = potential_fn_gen(*args)
            mean, tril = args[3], args[4]  # the prior's; the range is the chain's own
            sd = jnp.sqrt(jnp.sum(tril[i_onset] ** 2))
            lo, hi = mean[i_onset] - ONSET_RANGE_SD * sd, mean[i_onset] + ONSET_RANGE_SD * sd
        state = init_kernel(init, num_warmup, dense_mass=True,
                            target_accept_prob=target_accept, max_tree_depth=max_tree_depth,
                            model_args=args, rng_key=key)

        def step(state, k):
            state = sample_kernel(state, model_args=args)
            if onset_cells is not None:
                state = move_onset(k, state, potential, lo, hi)
            return state, (state.z, state.diverging, state.potential_energy)

        steps = num_warmup + num_samples
        ks = None if onset_cells is None else jax.random.split(k_moves, steps)
        _, draws = jax.lax.scan(step, state, ks, length=steps)
        return jax.tree.map(lambda a: a[num_warmup:], draws)

    run = jax.jit(jax.vmap(chain))
    k_chains, k_starts = jax.random.split(key)
    # Unit i's keys derive from i alone (fold_in), so its draws do not depend on the
    # other units. Chains start from independent prior draws (z from its Normal, beta
    # from its), with keys apart from the chains' own.
    units_i = jnp.arange(n)
    keys = jax.vmap(lambda i: jax.random.split(jax.random.fold_in(k_chains, i),
                                               num_chains))(units_i)
    eps = jax.vmap(lambda i: jax.random.normal(jax.random.fold_in(k_starts, i),
                                               (num_chains, len(names) + 1)))(units_i)
    eps_z, eps_b = np.asarray(eps[..., :-1]), np.asarray(eps[..., -1])
    length = max(s.size for s, _ in series)  # one length: every chunk shares a program
    out = []
    for start in range(0, n, chunk):
        # A ragged last chunk is filled with copies of its last unit (discarded), so that
        # it runs the same program.
        part = [min(i, n - 1) for i in range(start, start + chunk)]
        k = min(start + chunk, n) - start
        units = [series[i] for i in part]
        t, y, mask = pad_histories(units, length)
        means = np.stack([priors[i].mean for i in part])
        trils = np.stack([np.linalg.cholesky(priors[i].cov) for i in part])
        betas = np.array([priors[i].beta for i in part], dtype=float)
        z0 = means[:, None, :] + np.einsum("uij,ucj->uci", trils, eps_z[part])
        b0 = betas[:, None, 0] + betas[:, None, 1] * eps_b[part]
        args = tuple(np.repeat(a, num_chains, axis=0) for a in
                     (t, y, mask, means, trils, betas, np.asarray(w)[part],
                      np.asarray(nows)[part]))
        init = {"z": z0.reshape(chunk * num_chains, -1), "beta": b0.reshape(-1)}
        z, diverging, pe = run(keys[np.array(part)].reshape(-1), init, args)
        for i in range(k):
            c = slice(i * num_chains, (i + 1) * num_chains)
            out.append(summarise(z["z"][c], z["beta"][c], diverging[c], pe[c], names,
                                 nows[start + i]))
    return out
