"""Random-walk Metropolis-Hastings: the tutorial's sampler (An, Kim & Choi), kept as the
baseline that NUTS is compared with. NumPyro has no plain random-walk MH kernel."""

import jax
import jax.numpy as jnp
import numpy as np
from numpyro.infer.util import log_density

from .._custom_types import Key
from ._paris_bayes import paris_model, validate_measurements


def random_walk_metropolis(logdensity, x0, step, *, key: Key, num_samples: int,
                           burn_in: float = 0.2):
    """`num_samples` draws kept after discarding the first `burn_in` fraction of a single
    chain of `num_samples / (1 - burn_in)` Gaussian random-walk steps of scale `step`.

    **Returns:** `(samples (num_samples, d), acceptance_rate)`.
    """
    total = int(round(num_samples / (1.0 - burn_in)))
    x0 = jnp.asarray(x0, float)
    step = jnp.asarray(step, float)

    def body(carry, k):
        x, lp = carry
        k1, k2 = jax.random.split(k)
        proposal = x + step * jax.random.normal(k1, x.shape)
        lp_new = logdensity(proposal)
        accept = jnp.log(jax.random.uniform(k2)) < lp_new - lp
        x = jnp.where(accept, proposal, x)
        lp = jnp.where(accept, lp_new, lp)
        return (x, lp), (x, accept)

    _, (chain, accepted) = jax.jit(lambda c, ks: jax.lax.scan(body, c, ks))(
        (x0, logdensity(x0)), jax.random.split(key, total))
    kept = np.asarray(chain)[total - num_samples:]
    return kept, float(np.mean(np.asarray(accepted)))


def paris_mh(cycles, crack, dsigma: float, *, key: Key, a0: float = 0.01,
             num_samples: int = 5000, burn_in: float = 0.2,
             step=(0.05, 0.15, 5e-6), x0=(4.0, -23.0, 1e-3)):
    """The tutorial's method on the Paris model: random-walk MH over `(m, log_c, s)` with
    the same priors and likelihood as `paris_model` (fixed `a0`)."""
    cycles, crack = validate_measurements(cycles, crack)
    args = (jnp.asarray(cycles), float(dsigma))
    kwargs = {"crack_obs": jnp.asarray(crack), "a0": a0}

    def logdensity(x):
        params = {"m": x[0], "log_c": x[1], "s": x[2]}
        lp, _ = log_density(paris_model, args, kwargs, params)
        return jnp.where(jnp.isfinite(lp), lp, -jnp.inf)

    samples, acceptance = random_walk_metropolis(logdensity, jnp.asarray(x0), step, key=key,
                                                 num_samples=num_samples, burn_in=burn_in)
    flat = {"m": samples[:, 0], "log_c": samples[:, 1], "s": samples[:, 2],
            "a0": np.full(samples.shape[0], a0)}
    return flat, acceptance
