"""ETDRK4's compiled block products (platoon.apps.platoon.kernel._block_products) against the numpy path, and
the order of a block's states that lets them skip its zeros (platoon.core.expint.profile_order)."""

import numpy as np
import pytest

from platoon.apps.platoon.kernel import _block_products
from platoon.core.expint import BlockLinear


def chain(rng, d):
    """A chain of ``d`` states, each driven by the one before it, in a scrambled order: what a platoon following
    its predecessor is, state by state."""
    m = np.diag(-1.0 - rng.random(d)) + np.diag(rng.normal(size=d - 1), k=-1)
    order = rng.permutation(d)
    return m[np.ix_(order, order)]


def test_a_chain_is_laid_out_lower_triangular_and_its_products_skip_the_upper_zeros():
    rng = np.random.default_rng(5)
    lin = BlockLinear(6, [(np.arange(6), chain(rng, 6))])
    ((_, mats),) = lin.groups
    assert np.all(np.triu(mats[0], 1) == 0) and np.all(np.diag(mats[0]) != 0)
    coef = lin.coefficients(0.1)
    spans = coef.spans[2].reshape(3 * 6, 3)
    # Row r of the transposed [phi1 | phi2 | phi3] is column r % 6 of one of them: nonzero from its diagonal down.
    np.testing.assert_array_equal(spans[:, 0], np.tile(np.arange(6), 3))
    np.testing.assert_array_equal(spans[:, 1], 6)
    # Every state is its own part of the chain: no two columns share a span.
    np.testing.assert_array_equal(spans[:, 2], 1)


def test_the_states_of_one_part_share_a_span_and_are_taken_together():
    # Two parts of three states each, the second driven by the first (a leader and its follower, by p, v, a).
    rng = np.random.default_rng(3)
    part = rng.normal(size=(3, 3)) - 3.0 * np.eye(3)
    block = np.zeros((6, 6))
    block[:3, :3], block[3:, 3:], block[3:, :3] = part, part, rng.normal(size=(3, 3))
    lin = BlockLinear(6, [(np.arange(6), block)])
    spans = lin.coefficients(0.1).spans[0].reshape(6, 3)
    # Q's columns of the first part reach both parts, those of the second only the second.
    np.testing.assert_array_equal(spans, [[0, 6, 3], [0, 6, 2], [0, 6, 1], [3, 6, 3], [3, 6, 2], [3, 6, 1]])


def products(shared_max: int, batch: int, monkeypatch) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The compiled and the numpy update products of two sizes of blocks and free rows, and the batches' sizes:
    of size 4, seven blocks of one chain and two of a dense kind (in batches of up to ``batch``, or one by one
    where each block has its own copy), of size 3 one block. The dense kind's four columns share a span: three
    are taken together, then one."""
    monkeypatch.setattr("platoon.core.expint.SHARED_BLOCKS_MAX", shared_max)
    monkeypatch.setattr("platoon.core.expint.BATCH", batch)
    rng = np.random.default_rng(13)
    kinds = [chain(rng, 4), rng.normal(size=(4, 4)) - 4.0 * np.eye(4)]
    order = rng.permutation(50)
    blocks = [(order[4 * b : 4 * b + 4], kinds[int(b >= 7)]) for b in range(9)]
    blocks.append((order[36:39], rng.normal(size=(3, 3)) - 3.0 * np.eye(3)))
    lin = BlockLinear(50, blocks)
    assert lin.free.size == 11
    coef = lin.coefficients(0.1)
    layout = lin.layout
    vectors = rng.normal(size=(3, 50))
    weights = np.array([1.0, 0.5, 1.0 / 6.0])
    out = np.full(50, np.nan)
    scratch = (np.empty((4, batch)), np.empty((3 * 4, batch)), np.empty(4))
    _block_products(
        out, layout, coef.flat[2], coef.starts[:, 2], coef.spans[2], coef.span_starts[:, 2], vectors, weights, scratch
    )
    return out, lin.combine(coef.full, weights, list(vectors)), sorted(layout[1][:, 1])


@pytest.mark.parametrize(("shared_max", "batch", "sizes"), [(0, 4, [1] * 10), (8, 4, [1, 2, 3, 4]), (8, 32, [1, 2, 7])])
def test_compiled_products_are_the_numpy_products(shared_max, batch, sizes, monkeypatch):
    compiled, numpy_products, batches = products(shared_max, batch, monkeypatch)
    assert batches == sizes
    np.testing.assert_allclose(compiled, numpy_products, rtol=1e-14, atol=1e-14)


def test_a_block_alone_or_in_a_batch_of_any_size_sums_the_same_bits(monkeypatch):
    alone = products(0, 4, monkeypatch)[0]
    for batch in (2, 4, 32):
        np.testing.assert_array_equal(products(8, batch, monkeypatch)[0], alone)
