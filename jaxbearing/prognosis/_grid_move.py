r"""An independence Metropolis-Hastings move of scalar coordinates, each proposed from its
own conditional density tabulated on a grid: the step that lets a chain jump between
distant modes of a change point (an onset), which NUTS, moving continuously, does not.

NumPyro has no such kernel: `HMCGibbs` takes the update as a function (the population's
`share_update` is one), and the units' functional NUTS in `run_two_stage_batch` composes
it with each NUTS transition. Both use this one move.
"""

import jax
import jax.numpy as jnp


def grid_independence_step(key, log_conditional, v_old, lo: float, hi: float, cells: int,
                           *, outside: str = "stay"):
    r"""One independence MH step of every entry of `v_old` (coordinates independent given
    the rest, e.g. one per unit), restricted to `[lo, hi]`.

    - `log_conditional`: maps an array of the shape of `v_old` to the log density of each
      entry given everything else, elementwise (up to a constant per entry).
    - The proposal is piecewise constant: the conditional evaluated at the centres of
      `cells` equal cells of `[lo, hi]`, a cell drawn by its weight, then a point
      uniformly in it; independent of the current value, accepted with the
      Metropolis-Hastings ratio. It leaves the conditional restricted to `[lo, hi]`
      invariant, and the whole density invariant where the chain lies inside.
    - `outside`: what an entry outside `[lo, hi]` does. `"stay"` (it is not moved: the
      move is then reversible on the whole line, and another kernel brings the chain in)
      or `"enter"` (it is moved into the range unconditionally: right only where nothing
      else moves the entry, so that only a start can lie outside).

    A mode narrower than a cell is proposed into less often than its mass asks (its
    cell's weight is the density at the cell's centre): the chain still samples the
    right density, with more rejections there. Needs `lo < hi` and some cell of finite
    density for every entry (else the weights are NaN and the move is meaningless).
    """
    if outside not in ("stay", "enter"):
        raise ValueError(f"outside must be 'stay' or 'enter', got {outside!r}")
    v_old = jnp.asarray(v_old)
    shape = v_old.shape
    width = (hi - lo) / cells
    centres = lo + width * (jnp.arange(cells) + 0.5)
    grid = jax.vmap(lambda c: log_conditional(jnp.full(shape, c)))(centres)  # (cells, ...)
    grid = jnp.where(jnp.isnan(grid), -jnp.inf, grid)
    log_p = grid - jax.scipy.special.logsumexp(grid, axis=0)
    k_cell, k_pos, k_accept = jax.random.split(key, 3)
    cell = jax.random.categorical(k_cell, jnp.moveaxis(log_p, 0, -1))
    v_new = centres[cell] + width * (jax.random.uniform(k_pos, shape) - 0.5)
    old_cell = jnp.clip(jnp.floor((v_old - lo) / width).astype(int), 0, cells - 1)

    def weight(c):  # log_p of each entry's cell c
        return jnp.take_along_axis(log_p, c[None], axis=0)[0]

    log_ratio = (log_conditional(v_new) - log_conditional(v_old)
                 + weight(old_cell) - weight(cell))
    inside = (v_old >= lo) & (v_old <= hi)
    log_ratio = jnp.where(inside, log_ratio, jnp.inf if outside == "enter" else -jnp.inf)
    return metropolis(k_accept, v_old, v_new, log_ratio)


def metropolis(key, old, new, log_ratio):
    """`new` where a uniform draw accepts it by `log_ratio` (NaN: rejected), else `old`."""
    log_ratio = jnp.where(jnp.isnan(log_ratio), -jnp.inf, log_ratio)
    return jnp.where(jnp.log(jax.random.uniform(key, old.shape)) < log_ratio, new, old)
