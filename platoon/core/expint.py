r"""Exponential time differencing: ETDRK4 for ``y' = L y + N(t, y)`` with ``L`` block-diagonal.

Cox & Matthews (2002) integrate the linear part exactly and the rest with a
fourth-order Runge-Kutta quadrature. With :math:`E = e^{hL}`,
:math:`E_2 = e^{hL/2}`, :math:`Q = \tfrac h2 \varphi_1(hL/2)` and
:math:`\varphi_k = \varphi_k(hL)` one step from :math:`u` at :math:`t` is

.. math::
    a &= E_2 u + Q N(u, t), \qquad b = E_2 u + Q N(a, t + h/2), \\
    c &= E_2 a + Q\,(2 N(b, t + h/2) - N(u, t)), \\
    u^+ &= E u + h\big[(\varphi_1 - 3\varphi_2 + 4\varphi_3) N_u
    + 2(\varphi_2 - 2\varphi_3)(N_a + N_b) + (4\varphi_3 - \varphi_2) N_c\big].

The stages and the update are computed from ``f = L y + N`` itself, not
from ``N``: since :math:`Q L = E_2 - I`, :math:`a = u + Q f(u)`,
:math:`b = a + E_2 (u - a) + Q f(a)`,
:math:`c = (2b - u) + E_2 (a - 2b + u) + Q (2 f(b) - f(u))`, and (from
:math:`h\varphi_k(hL) L = \varphi_{k-1}(hL) - I/(k-1)!`) the update is

.. math::
    u^+ = c + \varphi_1 (3u - 2s + c + h f_u)
    + \varphi_2 \big(4(s - u - c) + h(2 f_s - 3 f_u - f_c)\big)
    + 4h \varphi_3 (f_u - f_s + f_c)

with :math:`s = a + b`, :math:`f_s = f(a) + f(b)`: no product by ``L``
itself, which would cost as much as a stage, and one product by
:math:`[\varphi_1 | \varphi_2 | \varphi_3]`.

Where ``L`` vanishes (rows no block covers) it is the classical RK4 step.
A step is exact when ``N`` is constant, whatever ``h``: a stiff but linear
part no longer bounds the step, only the smoothness of ``N`` does.

A part of ``N`` known as a quadratic in time on the step, a forcing
:math:`g(t + s) = g_0 + g_1 s + g_2 s^2` (a held V2V packet moved on by its
age), is integrated exactly in the stages too: each half-step stage adds
:math:`\tfrac h2 \varphi_1 g_0 + (\tfrac h2)^2 \varphi_2 g_1 + 2 (\tfrac h2)^3 \varphi_3 g_2`
at :math:`hL/2`, about its own start, in place of :math:`Q` times ``g`` at
one instant (a correction by :math:`[Q | P_2 | P_3]`, :class:`HalfStepForcing`).
The update needs no change: with ``g`` at ``t``, ``t + h/2``
and ``t + h`` in :math:`N_u, N_a + N_b, N_c` its weights already integrate
a quadratic exactly. Without it the stages miss ``g``'s drift over the half
step, which the stiff rows multiply into far-off stage states.

``L`` is given as dense blocks over index groups (:class:`BlockLinear`);
each block's :math:`e^{hL}, \varphi_1, \varphi_2, \varphi_3` come from one
matrix exponential of an augmented matrix, once per distinct block and
step, blocks of one size stacked, so that a step is a handful of batched
products. A block larger than :data:`DENSE_BLOCK_MAX` states (a long
platoon) is kept sparse instead and its phi-functions act on each stage's
vectors through ``scipy.sparse.linalg.expm_multiply`` of an augmented
sparse matrix (Al-Mohy & Higham 2011): nothing to cache, a few sparse
products per stage.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.linalg import expm_multiply

from platoon.core.packing import joined
from platoon.errors import StepSizeWarning

DENSE_BLOCK_MAX = 300
"""Largest block [states] whose phi-functions are computed densely (one expm of a 4d x 4d matrix each, kept);
larger ones act through expm_multiply on every stage."""
STEP_KEY_DECIMALS = 12
"""Steps are rounded to 1e-12 s before their coefficients are looked up, so that the record stops, which differ in
their last bits (0.4 - 0.30000000000000004), share one entry; the rounded step is the one taken."""
SHARED_BLOCKS_MAX = 8
"""A group of blocks with at most this many distinct matrices multiplies by each distinct one in turn, over all
the blocks that share it (one small matrix product each, and the matrices stay in the cache: measured with the
cache flushed first, as a SUMO step leaves it, 0.29 ms against 0.52 for 100 platoons of 6 kinds); one with more
multiplies every block by its own copy in one batched product."""
BATCH = 32
"""How many blocks that share a matrix the compiled products multiply at once, each coefficient read serving
all of them (:attr:`BlockLinear.layout`, :func:`platoon.apps.platoon.kernel._batch_products`). A batch's
entries of the vectors are gathered first, one row per coefficient row, so that the innermost loop runs over
the batch's blocks: 100 platoons of 6 kinds, 30 states each, a whole step's products took 98 against 143 us
with four blocks at a time."""
ANNOUNCED_EPISODES = 5
"""How many fallback episodes of a run each get their own warning; later ones are counted in one."""
LIMIT, FAST = "limit", "fast_weights"
"""The kinds of reason a step falls back for (:attr:`Fallback.by_kind`)."""

RHS = Callable[..., np.ndarray]


@dataclass(frozen=True)
class HalfStepForcing:
    """The matrices of a half step's exact forcing, per group of equal-size blocks.

    Attributes
    ----------
    h : float
        The full step [s].
    mats : list of (B, 3d, d) ndarray
        ``[Q | P_2 | P_3]`` per group, transposed, with ``P_2 = (h/2)^2 phi2(hL/2)`` and
        ``P_3 = 2 (h/2)^3 phi3(hL/2)``: a stage's forcing over its half step about its start is
        ``Q g_0 + P_2 g_1 + P_3 g_2``.
    """

    h: float
    mats: list[np.ndarray]


@dataclass(frozen=True)
class StepCoefficients:
    """ETDRK4's matrices for one step ``h``, per group of equal-size blocks.

    Attributes
    ----------
    h : float
        The step [s].
    q : list of (B, d, d) ndarray
        ``Q`` per group, transposed (row ``r`` is column ``r``), for the first stage. ``B`` is the
        group's number of blocks, or its number of distinct blocks where it multiplies by those
        (:data:`SHARED_BLOCKS_MAX`).
    half : list of (B, 2d, d) ndarray
        ``[E_2 | Q]`` per group, likewise, for the other two.
    full : list of (B, 3d, d) ndarray
        ``[phi1 | phi2 | phi3]`` at ``hL`` per group, likewise, for the update (module doc).
    flat : tuple of three 1-D ndarrays
        ``q``, ``half`` and ``full``, each kind's groups laid end to end: their arrays are views of these
        (what the compiled step reads, :attr:`BlockLinear.layout`).
    starts : (G, 3) int ndarray
        Where each group's ``q``, ``half`` and ``full`` begin in ``flat``.
    spans : tuple of three 1-D int ndarrays
        Per row of every matrix in ``flat`` (a column of the coefficient), where its nonzero entries begin
        and end, ``[lo, hi)``, and how many rows from it on have the same span, laid out as ``flat`` with
        triples in place of rows: the compiled products skip the zeros outside (:func:`profile_order`) and
        take rows of one span together (:func:`_nonzero_spans`).
    span_starts : (G, 3) int ndarray
        Where each group's spans begin in ``spans``.
    """

    h: float
    q: list[np.ndarray]
    half: list[np.ndarray]
    full: list[np.ndarray]
    flat: tuple[np.ndarray, np.ndarray, np.ndarray]
    starts: np.ndarray
    spans: tuple[np.ndarray, np.ndarray, np.ndarray]
    span_starts: np.ndarray

    @classmethod
    def laid_out(
        cls, h: float, q: list[np.ndarray], half: list[np.ndarray], full: list[np.ndarray]
    ) -> StepCoefficients:
        """The coefficients of each kind in one array per kind, each group's a view of it, and their rows' spans."""
        flat, views, starts, spans, span_starts = [], [], [], [], []
        for mats in (q, half, full):
            values, at = joined([m.ravel() for m in mats])
            flat.append(values)
            views.append([values[a : a + m.size].reshape(m.shape) for a, m in zip(at[:-1], mats, strict=True)])
            starts.append(at[:-1])
            rows, bounds = joined([_nonzero_spans(m).ravel() for m in mats])
            spans.append(rows.astype(np.int64, copy=False))
            span_starts.append(bounds[:-1])
        laid = [np.array(k, dtype=np.int64).T.reshape(len(q), 3) for k in (starts, span_starts)]
        return cls(h, *views, tuple(flat), laid[0], tuple(spans), laid[1])


def _nonzero_spans(mats: np.ndarray) -> np.ndarray:
    """Where each row of stacked matrices (B, k, d) has its first nonzero entry and ends past its last, and how
    many consecutive rows from it on share that span, (B, k, 3) int64 (``[0, 0)`` for a row of zeros).

    The states of one strongly connected part (a vehicle's position, speed and acceleration) are adjacent in
    :func:`profile_order`, and their columns share a span: the compiled products add such rows into each
    output in one pass, in the same order, a third of the reads and writes of the sums."""
    nonzero = mats != 0
    d = mats.shape[-1]
    anywhere = nonzero.any(axis=-1)
    lo = np.where(anywhere, nonzero.argmax(axis=-1), 0)
    hi = np.where(anywhere, d - nonzero[..., ::-1].argmax(axis=-1), 0)
    runs = np.ones(lo.shape, dtype=np.int64)
    same = (lo[..., :-1] == lo[..., 1:]) & (hi[..., :-1] == hi[..., 1:])
    for r in range(lo.shape[-1] - 2, -1, -1):
        runs[..., r] += np.where(same[..., r], runs[..., r + 1], 0)
    return np.stack([lo, hi, runs], axis=-1).astype(np.int64)


def profile_order(block: np.ndarray) -> np.ndarray:
    """An order of a block's states that puts each one after every state it depends on, directly or not, where
    the dependence allows: by the number of states it depends on, ties in the given order.

    Where one state depends on another without the converse, it depends on strictly more states. In this
    order a block whose states form an acyclic chain of strongly connected parts (a platoon following its
    predecessors) is lower block-triangular, and so are its phi-functions: each column's nonzeros start at
    its own part (:attr:`StepCoefficients.spans`), about half the entries of a dense product for a chain.
    """
    d = block.shape[0]
    reach = (np.asarray(block) != 0) | np.eye(d, dtype=bool)
    # Squaring doubles the length of the paths covered: ceil(log2 d) squarings cover every path.
    for _ in range(int(np.ceil(np.log2(max(d, 2))))):
        reach = (reach.astype(np.float64) @ reach.astype(np.float64)) > 0
    return np.argsort(reach.sum(axis=1), kind="stable")


def phi_functions(z: np.ndarray, order: int) -> list[np.ndarray]:
    r"""``[e^z, phi_1(z), ..., phi_order(z)]`` of stacked square matrices ``z`` (B, d, d).

    The exponential of the augmented matrix ``[[z, I, 0, ...], [0, 0, I, ...], ..., [0, ..., 0]]``
    holds :math:`e^z, \varphi_1(z), \dots, \varphi_p(z)` in its first block row
    (Higham, *Functions of Matrices*, Thm. 10.11), with
    :math:`\varphi_k(z) = \sum_{j \ge 0} z^j / (j + k)!`: exact at a singular ``z``, where
    :math:`z^{-1}(e^z - I)` is not.
    """
    B, d, _ = z.shape
    m = (order + 1) * d
    aug = np.zeros((B, m, m))
    aug[:, :d, :d] = z
    eye = np.eye(d)
    for k in range(order):
        aug[:, k * d : (k + 1) * d, (k + 1) * d : (k + 2) * d] = eye
    ex = scipy.linalg.expm(aug)
    return [ex[:, :d, k * d : (k + 1) * d] for k in range(order + 1)]


def phi_action(z: sp.csr_array, v: np.ndarray, ws: Sequence[np.ndarray]) -> np.ndarray:
    r"""``e^z v + sum_k phi_k(z) w_k`` for a sparse ``z`` (d, d), without forming any phi-function.

    The exponential of ``[[z, W], [0, J]]`` with ``W = [w_p, ..., w_1]`` and ``J`` the p x p shift applied to
    ``[v; e_p]`` holds it in its first d entries (Al-Mohy & Higham, SIAM J. Sci. Comput. 33, 2011, Sec. 2).
    """
    p = len(ws)
    aug = sp.block_array([[z, sp.csr_array(np.column_stack(ws[::-1]))], [None, sp.eye_array(p, k=1)]], format="csr")
    return expm_multiply(aug, np.concatenate([v, np.eye(p)[-1]]))[: z.shape[0]]


def _transposed(mats: np.ndarray) -> np.ndarray:
    """Stacked matrices (B, d, k) as (B, k, d), contiguous: the layout of the coefficients."""
    return np.ascontiguousarray(mats.transpose(0, 2, 1))


class BlockLinear:
    """A block-diagonal linear part ``L`` of a state of ``size`` entries, and its ETDRK4 coefficients per step.

    Parameters
    ----------
    size
        Length of the state.
    blocks
        ``(indices, block)`` pairs: ``L[ix_(indices, indices)] = block`` (d, d) [1/s], dense or sparse; the
        index sets are disjoint. Rows no block covers have ``L = 0``.

    Attributes
    ----------
    groups : list of ((B, d) int ndarray, (B, d, d) ndarray)
        The blocks of up to :data:`DENSE_BLOCK_MAX` states, stacked by size, each with its states in
        :func:`profile_order`.
    large : list of ((d,) int ndarray, (d, d) sparse)
        The larger ones.
    free : ndarray
        Indices no block covers.
    """

    def __init__(self, size: int, blocks: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        by_size: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        self.large: list[tuple[np.ndarray, sp.csr_array]] = []
        orders: dict[bytes, np.ndarray] = {}
        for idx, block in blocks:
            idx = np.asarray(idx, dtype=int)
            if block.shape != (idx.size, idx.size):
                raise ValueError(f"a block over {idx.size} indices has shape {block.shape}")
            if idx.size > DENSE_BLOCK_MAX:
                self.large.append((idx, sp.csr_array(block, dtype=float)))
                continue
            block = block.toarray() if sp.issparse(block) else np.asarray(block, dtype=float)
            # Once per distinct block: platoons built alike share one, and a block of 300 states takes 0.2 s.
            key = block.tobytes()
            if key not in orders:
                orders[key] = profile_order(block)
            order = orders[key]
            ids, mats = by_size.setdefault(idx.size, ([], []))
            ids.append(idx[order])
            mats.append(block[np.ix_(order, order)])
        self.size = int(size)
        self.groups = [(np.stack(ids), np.stack(mats)) for _, (ids, mats) in sorted(by_size.items())]
        # Platoons built alike share a block: their phi-functions are computed once, then laid out per block,
        # or kept once and applied to all the blocks that share them (self._shared).
        self._distinct = [np.unique(m.reshape(m.shape[0], -1), axis=0, return_inverse=True) for _, m in self.groups]
        self._shared: list[list[tuple[np.ndarray, np.ndarray]] | None] = []
        for (idx, _), (flat, which) in zip(self.groups, self._distinct, strict=True):
            kinds = [np.flatnonzero(which.ravel() == k) for k in range(flat.shape[0])]
            self._shared.append([(rows, idx[rows]) for rows in kinds] if len(kinds) <= SHARED_BLOCKS_MAX else None)
        covered = np.concatenate([np.zeros(0, int)] + [g[0].ravel() for g in self.groups] + [i for i, _ in self.large])
        if np.unique(covered).size != covered.size or (covered.size and not 0 <= covered.min() <= covered.max() < size):
            raise ValueError("the blocks' index sets must be disjoint and inside the state")
        self.free = np.setdiff1d(np.arange(self.size), covered)
        self._coefficients: dict[float, StepCoefficients] = {}
        self._forcing: dict[float, HalfStepForcing] = {}

    @staticmethod
    def _multiply(
        out: np.ndarray,
        x: np.ndarray,
        idx: np.ndarray,
        mats: np.ndarray,
        shared: list[tuple[np.ndarray, np.ndarray]] | None,
    ) -> None:
        """``out[idx[b]] = M_b x[b]`` for every block ``b`` of a group: ``mats`` (B, k, d) one per block, or
        with ``shared`` (K, k, d) one per distinct block, each applied to the blocks ``shared[k]`` holds; each
        ``M`` transposed."""
        if shared is None:
            out[idx] = np.matmul(x[:, None, :], mats)[:, 0, :]
            return
        for m, (rows, where) in zip(mats, shared, strict=True):
            out[where] = x[rows] @ m

    def fingerprint(self) -> bytes:
        """The blocks' indices and entries: equal for equal linear parts."""
        parts = [idx.tobytes() + mats.tobytes() for idx, mats in self.groups]
        parts += [idx.tobytes() + m.data.tobytes() + m.indices.tobytes() + m.indptr.tobytes() for idx, m in self.large]
        return b"".join(parts)

    def coefficients(self, h: float) -> StepCoefficients:
        """The step's matrices of the dense blocks, computed on the first request of ``h`` [s] and kept."""
        if h not in self._coefficients:
            q, half, full = [], [], []
            for (_, mats), (flat, which), shared in zip(self.groups, self._distinct, self._shared, strict=True):
                d = mats.shape[-1]
                distinct = flat.reshape(-1, d, d)
                _, p1, p2, p3 = phi_functions(h * distinct, 3)
                e2, q1 = phi_functions(0.5 * h * distinct, 1)
                lay = slice(None) if shared is not None else which.ravel()
                q.append(_transposed((0.5 * h * q1)[lay]))
                half.append(_transposed(np.concatenate([e2, 0.5 * h * q1], axis=-1)[lay]))
                full.append(_transposed(np.concatenate([p1, p2, p3], axis=-1)[lay]))
            self._coefficients[h] = StepCoefficients.laid_out(h, q, half, full)
        return self._coefficients[h]

    def forcing_coefficients(self, h: float) -> HalfStepForcing:
        """The half step's forcing matrices for the step ``h`` [s] (:class:`HalfStepForcing`), kept."""
        if h not in self._forcing:
            mats = []
            for (_, m), (flat, which), shared in zip(self.groups, self._distinct, self._shared, strict=True):
                d = m.shape[-1]
                _, q1, q2, q3 = phi_functions(0.5 * h * flat.reshape(-1, d, d), 3)
                lay = slice(None) if shared is not None else which.ravel()
                g = 0.5 * h
                mats.append(_transposed(np.concatenate([g * q1, g**2 * q2, 2.0 * g**3 * q3], axis=-1)[lay]))
            self._forcing[h] = HalfStepForcing(h, mats)
        return self._forcing[h]

    @property
    def cached_steps(self) -> list[float]:
        """The steps whose coefficients are kept [s]."""
        return list(self._coefficients)

    @cached_property
    def layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """What the compiled step reads of a part with no block larger than :data:`DENSE_BLOCK_MAX`
        (:func:`platoon.apps.platoon.kernel._block_products`); None for any other.

        Every group's block indices (B, d) laid end to end; its blocks in batches (K, 2 + BATCH) of
        up to :data:`BATCH` that multiply by one entry of its coefficients, likewise: that entry, how
        many blocks, and their numbers in the group (the unused places repeat the first); per group
        (G, 6) its offset in the indices, ``B``, ``d``, its first batch, how many batches and how many
        entries of coefficients; and the free rows.
        """
        if self.large:
            return None
        idx, batches, meta, at, on = [], [], [], 0, 0
        for (ids, _), shared in zip(self.groups, self._shared, strict=True):
            blocks, d = ids.shape
            idx.append(ids.ravel())
            kinds = [rows for rows, _ in shared] if shared is not None else [[b] for b in range(blocks)]
            mine = [
                [k, len(part), *part, *[part[0]] * (BATCH - len(part))]
                for k, rows in enumerate(kinds)
                for part in (list(rows[i : i + BATCH]) for i in range(0, len(rows), BATCH))
            ]
            batches += mine
            meta.append((at, blocks, d, on, len(mine), len(kinds)))
            at, on = at + blocks * d, on + len(mine)
        return (
            np.concatenate(idx).astype(np.int64) if idx else np.zeros(0, np.int64),
            np.array(batches, dtype=np.int64).reshape(-1, 2 + BATCH),
            np.array(meta, dtype=np.int64).reshape(-1, 6),
            self.free.astype(np.int64),
        )

    def combine(
        self, mats: list[np.ndarray], free_weights: Sequence[float], vectors: Sequence[np.ndarray]
    ) -> np.ndarray:
        """``sum_k M_k x_k`` with the blocks ``[M_1 | M_2 | ...]`` of each group and scalar weights on the free rows."""
        out = np.empty(self.size)
        for (idx, _), m, shared in zip(self.groups, mats, self._shared, strict=True):
            self._multiply(out, np.concatenate([v[idx] for v in vectors], axis=-1), idx, m, shared)
        free = self.free
        if free.size:
            out[free] = sum(w * v[free] for w, v in zip(free_weights, vectors, strict=True))
        return out

    def stage(self, coef: StepCoefficients, shift: np.ndarray, x: np.ndarray | None, fx: np.ndarray) -> np.ndarray:
        """``shift + E_2 x + Q fx``: a stage of ETDRK4 from ``shift + x`` on ``f``'s values ``fx``, which is
        ``E_2 (shift + x) + Q (fx - L shift)`` since ``Q L = E_2 - I`` (module doc); ``x`` None: zero."""
        h = coef.h
        # The first stage has no E_2 term: Q alone.
        out = self.combine(coef.q, (0.5 * h,), (fx,)) if x is None else self.combine(coef.half, (1.0, 0.5 * h), (x, fx))
        out += shift
        for idx, m in self.large:
            start = shift[idx] if x is None else shift[idx] + x[idx]
            out[idx] = phi_action(0.5 * h * m, start, [0.5 * h * (fx[idx] - m @ shift[idx])])
        return out

    def forcing_correction(self, coef: HalfStepForcing, dq: np.ndarray, g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
        """``Q dq + P_2 g1 + P_3 g2`` (:class:`HalfStepForcing`): what a forcing adds to a stage beyond ``Q``
        times its value at one instant."""
        half = 0.5 * coef.h
        out = self.combine(coef.mats, (half, half**2 / 2.0, half**3 / 3.0), (dq, g1, g2))
        for idx, m in self.large:
            ws = [half * dq[idx], half**2 * g1[idx], 2.0 * half**3 * g2[idx]]
            out[idx] = phi_action(half * m, np.zeros(idx.size), ws)
        return out

    def update(
        self,
        coef: StepCoefficients,
        u: np.ndarray,
        ab: np.ndarray,
        c: np.ndarray,
        f_u: np.ndarray,
        f_ab: np.ndarray,
        f_c: np.ndarray,
    ) -> np.ndarray:
        """The step's result from the stages ``ab = a + b`` and ``c`` and ``f``'s values, ``f_ab = f(a) + f(b)``:
        ``c + phi1 w_1 + phi2 w_2 + phi3 w_3`` (module doc), the classical RK4 step on the rows no block covers,
        where ``phi_k = 1 / k!``."""
        h = coef.h
        w1 = 3.0 * u - 2.0 * ab + c + h * f_u
        w2 = 4.0 * (ab - u - c) + h * (2.0 * f_ab - 3.0 * f_u - f_c)
        w3 = 4.0 * h * (f_u - f_ab + f_c)
        out = self.combine(coef.full, (1.0, 0.5, 1.0 / 6.0), (w1, w2, w3))
        out += c
        for idx, m in self.large:
            nu, nab, nc = f_u[idx] - m @ u[idx], f_ab[idx] - m @ ab[idx], f_c[idx] - m @ c[idx]
            # F_1 N_u + F_2 S + F_3 N_c regrouped by phi_k: h phi_1 N_u + h phi_2 (2 S - 3 N_u - N_c)
            # + 4 h phi_3 (N_u - S + N_c)
            ws = [h * nu, h * (2.0 * nab - 3.0 * nu - nc), 4.0 * h * (nu - nab + nc)]
            out[idx] = phi_action(h * m, u[idx], ws)
        return out


Limited = Callable[[], str | None]
"""Why a command or force limit bound in the evaluations since the last call (None: none did); resets."""

Fast = Callable[[np.ndarray, float], str | None]
"""Why the explicit part ``N`` at the state ``y`` is too fast for a step ``h`` [s], or None where it is not."""

Step = Callable[[float, np.ndarray, StepCoefficients], np.ndarray]
"""One ETDRK4 step of ``coef.h`` from ``(t, u)`` on the linear part's coefficients ``coef``: the new state (``u``
is left as it is), the evaluations' limits noted as :data:`Limited` reports them."""

Forcing = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""``g_0, g_1, g_2`` of the part of ``N`` that is a quadratic in time about ``t`` [s]: ``g(t + s) = g_0 + g_1 s
+ g_2 s^2`` over the piece, each the size of the state."""


@dataclass(frozen=True)
class SplitRHS:
    """A right-hand side ``f`` with its exact linear part, what ETDRK4 integrates on one piece.

    Attributes
    ----------
    f : callable
        The full right-hand side ``f(t, y, out=None)``.
    linear : BlockLinear
        ``L``; ETDRK4 treats ``N = f - L y`` explicitly.
    limited : callable or None
        Where the split holds only inside limits (saturations): says whether one bound since it was last asked
        (:data:`Limited`); a step where one did is taken again with RK4 at :attr:`Fallback.step`.
    forcing : callable or None
        The part of ``N`` that is a quadratic in time on the piece (:data:`Forcing`), which the stages integrate
        exactly; None: none.
    fast : callable or None
        Asked before every step (:data:`Fast`): a step whose ``N`` moves too fast for its explicit quadrature is
        taken with RK4 at :attr:`Fallback.step` instead.
    step : callable or None
        :func:`etdrk4_step` compiled whole, ``step(t, u, coef)`` (:data:`Step`): what it takes instead, where
        given.
    """

    f: RHS
    linear: BlockLinear
    limited: Limited | None = None
    forcing: Forcing | None = None
    fast: Fast | None = None
    step: Step | None = None


class Fallback:
    """RK4 at a small step wherever ETDRK4 does not hold (a limit made its split inexact, or its explicit part
    moves too fast for the step), announced once per episode.

    An episode is a run of consecutive steps taken with RK4 instead for one kind of reason. One
    :class:`platoon.errors.StepSizeWarning` starts each, saying when and
    why; after :data:`ANNOUNCED_EPISODES` of them one more says that later
    ones go unannounced.

    Parameters
    ----------
    step
        The RK4 step of a step taken again [s].

    Attributes
    ----------
    episodes : list of dict
        ``{"t_s", "reason", "kind"}`` of each episode's first step, announced or not.
    steps : int
        How many ETDRK4 steps were taken with RK4 instead.
    by_kind : dict of str to int
        Those steps per kind of reason: :data:`LIMIT` (a command or force limit bound), :data:`FAST` (the
        explicit part too fast for the step).
    """

    def __init__(self, step: float) -> None:
        if not step > 0:
            raise ValueError(f"the fallback step must be positive, got {step}")
        self.step = float(step)
        self.episodes: list[dict] = []
        self.steps = 0
        self.by_kind: dict[str, int] = {}
        self._open = False

    def begin(self, t: float, h: float, reason: str, kind: str) -> None:
        """Record that the step of ``h`` [s] from ``t`` [s] falls back, for ``reason`` of ``kind``."""
        self.steps += 1
        self.by_kind[kind] = self.by_kind.get(kind, 0) + 1
        # A step that falls back for another kind of reason than the one before it starts an episode of its own.
        if self._open and self.episodes[-1]["kind"] == kind:
            return
        self._open = True
        self.episodes.append({"t_s": t, "reason": reason, "kind": kind})
        count = len(self.episodes)
        if count > ANNOUNCED_EPISODES + 1:
            return
        if count == ANNOUNCED_EPISODES + 1:
            msg = f"t = {t:.6g} s: ETDRK4 falls back to RK4 again; further episodes go unannounced"
        else:
            msg = (
                f"t = {t:.6g} s: {reason}; the step of {h:g} s and those after it run RK4 at {self.step:g} s "
                "(integrator.fallback_step) while that lasts"
            )
        warnings.warn(msg, StepSizeWarning, stacklevel=4)

    def end(self) -> None:
        """An ETDRK4 step went through: the episode, if any, is over."""
        self._open = False


def forcing_corrections(lin: BlockLinear, forcing: Forcing, t: float, h: float) -> np.ndarray:
    """What a forcing adds to ETDRK4's three stages of the step ``h`` [s] from ``t`` beyond ``Q`` times its
    value at one instant, (3, size): the stages integrate it over their half step instead of holding it
    (:meth:`BlockLinear.forcing_correction`). It does not depend on the stages."""
    half = lin.forcing_coefficients(h)
    (g0_u, g1_u, g2), (g0_m, g1_m, _) = forcing(t), forcing(t + 0.5 * h)
    dq = g0_u - g0_m
    return np.stack(
        [
            lin.forcing_correction(half, np.zeros_like(dq), g1_u, g2),
            lin.forcing_correction(half, dq, g1_u, g2),
            lin.forcing_correction(half, dq, g1_m, g2),
        ]
    )


def etdrk4_step(split: SplitRHS, t: float, u: np.ndarray, coef: StepCoefficients) -> np.ndarray:
    """One ETDRK4 step of ``coef.h`` from ``(t, u)``; returns the new state (``u`` is left as it is)."""
    if split.step is not None:
        return split.step(t, u, coef)
    h, lin, f = coef.h, split.linear, split.f
    corrections = None if split.forcing is None else forcing_corrections(lin, split.forcing, t, h)
    f_u = f(t, u)
    a = lin.stage(coef, u, None, f_u)
    if corrections is not None:
        a += corrections[0]
    f_a = f(t + 0.5 * h, a)
    b = lin.stage(coef, a, u - a, f_a)
    if corrections is not None:
        b += corrections[1]
    f_b = f(t + 0.5 * h, b)
    shift = 2.0 * b - u
    c = lin.stage(coef, shift, a - shift, 2.0 * f_b - f_u)
    if corrections is not None:
        c += corrections[2]
    f_c = f(t + h, c)
    f_a += f_b
    return lin.update(coef, u, a + b, c, f_u, f_a, f_c)


def etdrk4_steps(
    split: SplitRHS,
    t: float,
    y: np.ndarray,
    target: float,
    h: float,
    fallback: Fallback | None,
    rk4: Callable[[RHS, float, np.ndarray, float, float], tuple[float, np.ndarray, int]],
) -> tuple[float, np.ndarray, int]:
    """Advance ``y`` from ``t`` to ``target`` with ETDRK4 steps of ``h``, the last one shortened to land on it.

    ``rk4(f, t, y, target, step)`` takes a step instead where ``split.fast`` says ``N`` is too fast for it, and
    again where ``split.limited`` says a limit bound in it (with a ``fallback``; without one, every step is
    ETDRK4's and stands).
    """
    if not isinstance(split, SplitRHS):
        raise ValueError("etdrk4 needs a piece that returns a SplitRHS (a right-hand side with its linear part)")
    nfev = 0
    if split.limited is not None:
        split.limited()  # forget evaluations before this stretch
    while t < target:
        last = target - t < h * (1 + 1e-9)
        dt = target - t if last else h
        # A step within 1e-9 of h is h, as in RK4's loop: one coefficient set serves the whole grid.
        hk = h if abs(dt - h) <= 1e-9 * h else round(dt, STEP_KEY_DECIMALS) or dt
        end = target if last else t + h
        reason = split.fast(y, hk) if split.fast is not None and fallback is not None else None
        kind = FAST
        if reason is None:
            y_new = etdrk4_step(split, t, y, split.linear.coefficients(hk))
            nfev += 4
            reason = split.limited() if split.limited is not None and fallback is not None else None
            if reason is not None:
                reason += ", so the linear part ETDRK4 integrates exactly no longer holds"
                kind = LIMIT
        if reason is None:
            y = y_new
            if fallback is not None:
                fallback.end()
        else:
            fallback.begin(t, dt, reason, kind)  # type: ignore[union-attr]
            _, y, n = rk4(split.f, t, y, end, fallback.step)  # type: ignore[union-attr]
            split.limited()  # the fallback's own evaluations bound the limits, as expected
            nfev += n
        t = end
    return target, y, nfev
