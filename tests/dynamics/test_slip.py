"""The slip table's knots: unit normals that depend on the key alone."""

import jax
import jax.numpy as jnp
import numpy as np

import jaxbearing as jb


def _draws(keys):
    return np.asarray(jax.vmap(lambda k: jb.SlipTable.draw(9, key=k).xi)(keys))


def test_knots_are_independent_unit_normals():
    # 64 members x 9 balls x 4096 knots (2.4e6 values): the standard errors of the mean
    # and the variance are 6.5e-4 and 9.2e-4; 5 of them allowed. A float32 draw widened
    # to float64 keeps float32's values exactly.
    xi = _draws(jax.random.split(jax.random.key(0), 64))
    assert xi.dtype == np.float64 and xi.shape == (64, 9, jb.dynamics._slip.KNOTS)
    np.testing.assert_array_equal(xi, xi.astype(np.float32).astype(np.float64))
    x = xi.ravel()
    se = 1.0 / np.sqrt(x.size)
    assert abs(x.mean()) < 5 * se and abs(x.var() - 1.0) < 5 * np.sqrt(2) * se
    # lag-1 correlation along the knots and between balls of a member: both ~N(0, se)
    rows = xi.reshape(-1, xi.shape[-1])
    lag1 = np.mean(rows[:, 1:] * rows[:, :-1])
    balls = np.mean(xi[:, 0] * xi[:, 1])
    assert abs(lag1) < 5 * se and abs(balls) < 5 * np.sqrt(xi.shape[0] * xi.shape[-1]) ** -1
    assert len({r.tobytes() for r in rows}) == rows.shape[0]  # no repeated row
    # the tails of a normal: 0.27 % beyond 3 sd (s.e. 3.3e-5)
    assert abs(np.mean(np.abs(x) > 3.0) - 0.0026998) < 2e-4


def test_knots_depend_on_the_key_only():
    # The same values eagerly, under jit and vmap, from a legacy PRNGKey, and whatever
    # threefry layout the caller's program uses (the draw sets its own).
    key = jax.random.key(7)
    ref = np.asarray(jb.SlipTable.draw(9, key=key).xi)
    np.testing.assert_array_equal(np.asarray(jax.jit(
        lambda k: jb.SlipTable.draw(9, key=k).xi)(key)), ref)
    np.testing.assert_array_equal(_draws(jnp.stack([key, key]))[1], ref)
    np.testing.assert_array_equal(np.asarray(jb.SlipTable.draw(
        9, key=jax.random.PRNGKey(7)).xi), ref)
    before = jax.config.jax_threefry_partitionable
    for layout in (True, False):
        with jax.threefry_partitionable(layout):
            np.testing.assert_array_equal(np.asarray(jb.SlipTable.draw(9, key=key).xi), ref)
            np.testing.assert_array_equal(np.asarray(jax.jit(
                lambda k: jb.SlipTable.draw(9, key=k).xi)(key)), ref)
    # ... and the caller's own setting is left as it was
    assert jax.config.jax_threefry_partitionable == before
    assert not np.array_equal(np.asarray(jb.SlipTable.draw(9, key=jax.random.key(8)).xi),
                              ref)
