r"""The platoon's on-board loop compiled: Eq. (6.1) under Eq. (6.2), Eq. (6.6), the limits, and RK4 over it.

What :meth:`PlatoonProblem.piece <platoon.apps.platoon.assembly.PlatoonProblem.piece>`
evaluates with numpy whole-array operations, done here in one numba loop per
vehicle: at a thousand vehicles each numpy pass is bound by its call
overhead (about a microsecond, thousands of passes per SUMO step), not by
the arithmetic. The kernel takes

- any weighted digraph, as the links in force grouped by receiver
  (:class:`platoon.controllers.neighbours.LinkTable`): the senders' current
  states, or the V2V packets each follower holds, moved on by their age;
- heterogeneous vehicles: each its own mass, lag and drag, force limits
  (Eq. (6.2) clipped), and command limits (acceleration and jerk);
- a control law that provides its compiled form
  (:class:`platoon.controllers.hu2020.AdaptiveLawArrays`: Theorem 6.3.1's
  law, Eq. (6.6)); other laws run the numpy path;
- the SUMO bridge's modes (:class:`Supervision`): the fallback's ACC on the
  radar for members off the law, their weights held, closing up to the
  formation, the blend after a switch, and the road's speed caps on the leaders;
- the RK4 step re-checked before every step against the controller's pole
  bound (:class:`platoon.controllers.hu2020.ClosedLoopBound`): a step the
  bound refuses is handed back, and :func:`platoon.core.integrate._rk4_steps`
  sub-steps it on the right-hand side with its warning.

Every operation is the numpy path's, in its order, except the sum over each
follower's links and, where no engine force limit is finite, the plant:
Eq. (6.2) unclipped cancels Eq. (6.1)'s drag exactly, and the kernel takes
the lag ``tau a' + a = u`` it leaves instead of the two sides' terms that
cancel. The two agree to rounding (``tests/integration/test_kernel.py``:
1e-12 m over every platoon built-in, a weighted cyclic digraph, V2V with loss
and delay through a fallback).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from platoon.controllers.hu2020 import AdaptiveLawArrays, ClosedLoopBound
from platoon.controllers.neighbours import LinkTable
from platoon.core.integrate import Substeps
from platoon.core.jit import njit
from platoon.core.signals import Signal
from platoon.vehicles.longitudinal import CommandLimits, Fleet

# Columns of PlatoonKernel.par: Eq. (6.1), (6.2) constants, limits, the law's projection and rates.
HALF_K, K_AERO, D_M, INV_TAU, INV_TAU_MASS, MASS, HALF_AERO, TAU_AERO, MECH = range(9)
F_MIN, F_MAX, U_MIN, U_MAX, JERK_BAND, K_P, K_V, K_A, BIAS, INV_TAU0, RHO = range(9, 20)
COLUMNS = 20


# Rows of the fallback's arrays (Supervision.rows) and its scalars (Supervision.knobs): the SUMO bridge's modes.
OFF, CLOSING, T_SWITCH, A_SWITCH, GAP_SWITCH, RATE_SWITCH, RADAR_GAP, RADAR_SPEED, RADAR_P, HEADWAY = range(10)
FORMATION_0, FORMATION_1, CAPPED, BEHIND, V_REF, ALLOWED = range(10, 16)
ROWS = 16
RADAR_T, STANDSTILL, K_GAP, K_SPEED, ACC_MAX, ACC_BRAKE, BLEND_TIME, CLOSE_TIME, SPEED_GAIN, RESUME_ACCEL = range(10)
KNOBS = 10


@njit(cache=True)
def _clip(u, lo, hi, band, a):
    """The command ``u`` within ``[lo, hi]`` and within ``band`` of the acceleration ``a`` [m/s^2]
    (:meth:`platoon.vehicles.longitudinal.CommandLimits.apply`)."""
    u = min(max(u, lo), hi)
    return min(max(u, a - band), a + band)


@njit(cache=True)
def _limit(par, j, u, a):
    """Vehicle ``j``'s command ``u`` within its acceleration and jerk limits at acceleration ``a``."""
    return _clip(u, par[U_MIN, j], par[U_MAX, j], par[JERK_BAND, j], a)


@njit(cache=True)
def _lag(x, out, par, j, n1, n2, c):
    """Vehicle ``j``'s rates with no engine force limit: Eq. (6.2) unclipped cancels Eq. (6.1)'s drag exactly,
    leaving ``tau a' + a = c`` (module docstring), and ``p' = v``, ``v' = a``; ``n1``, ``n2`` are ``n`` and
    ``2 n``, unsigned as ``j`` (:func:`_rates`)."""
    a = x[n2 + j]
    out[j] = x[n1 + j]
    out[n1 + j] = a
    out[n2 + j] = (c - a) * par[INV_TAU, j]


@njit(cache=True)
def _engine_force(par, j, c, v, a):
    """Eq. (6.2): the engine force [N] that gives vehicle ``j`` the command ``c`` [m/s^2] at speed ``v``
    [m/s] and acceleration ``a`` [m/s^2], before the force limits."""
    return c * par[MASS, j] + (par[HALF_AERO, j] * v + par[TAU_AERO, j] * a) * v + par[MECH, j]


@njit(cache=True)
def _fallback(t, p, v, j, rows, knobs):
    """The ACC command of member ``j`` off the law at ``t`` [s], position ``p`` [m], speed ``v`` [m/s]
    (:meth:`platoon.backends.sumo.bridge.Bridge._fallback_command`)."""
    since = t - rows[T_SWITCH, j]
    # The radar's last reading, moved on by the vehicle ahead's and the member's own motion.
    gap = rows[RADAR_GAP, j] + rows[RADAR_SPEED, j] * (t - knobs[RADAR_T]) - (p - rows[RADAR_P, j])
    if np.isnan(gap):
        return 0.0
    settled = knobs[STANDSTILL] + rows[HEADWAY, j] * v
    opened = rows[GAP_SWITCH, j] + rows[RATE_SWITCH, j] * min(since, 1e9)
    desired = min(settled, opened)
    rate = rows[RATE_SWITCH, j] if opened < settled else 0.0
    if rows[CLOSING, j] > 0:
        # closing_profile of the bridge: the rest of the distance to close, and how fast it shrinks.
        formation = rows[FORMATION_0, j] + rows[FORMATION_1, j] * v
        speed, settle = rows[RATE_SWITCH, j], knobs[CLOSE_TIME]
        distance = max(rows[GAP_SWITCH, j] - formation, 0.0)
        knee = speed * settle
        linear = max(distance - knee, 0.0) / max(speed, 1e-12)
        if since < linear:
            left, rate = distance - speed * since, -speed
        else:
            left = min(distance, knee) * np.exp(-max(since - linear, 0.0) / settle)
            rate = -(left / settle)
        desired = formation + left
    u = knobs[K_GAP] * (gap - desired) + knobs[K_SPEED] * (rows[RADAR_SPEED, j] - v - rate)
    return min(max(u, -knobs[ACC_BRAKE]), knobs[ACC_MAX])


@njit(cache=True)
def _supervise(t, x, u, out, par, fol, rows, knobs):
    """The bridge's modes on the law's commands ``u``: the road's cap on the leaders, the fallback's ACC for
    members off the law (their weights held), the blend from the acceleration at a switch;
    :meth:`platoon.backends.sumo.bridge.Bridge.controls`."""
    n = par.shape[1]
    for k in range(fol.size):
        if rows[OFF, fol[k]] > 0:
            out[3 * n + k] = 0.0
    blend, gain = knobs[BLEND_TIME], knobs[SPEED_GAIN]
    for j in range(n):
        c = _limit(par, j, u[j], x[2 * n + j])
        if rows[CAPPED, j] > 0:
            # The road's cap on a leader (SpeedGovernor.cap): below the lane's allowed speed, resuming its
            # reference speed where it fell behind it.
            v = x[n + j]
            resume = min(gain * (rows[V_REF, j] - v), knobs[RESUME_ACCEL]) if rows[BEHIND, j] > 0 else 0.0
            c = _limit(par, j, min(c + resume, gain * (rows[ALLOWED, j] - v)), x[2 * n + j])
        if rows[OFF, j] > 0:
            c = _fallback(t, x[j], x[n + j], j, rows, knobs)
        since = t - rows[T_SWITCH, j]
        if since < blend:
            beta = min(max(since / blend, 0.0), 1.0) if blend > 0 else 1.0
            c = rows[A_SWITCH, j] + beta * (c - rows[A_SWITCH, j])
        u[j] = c


@njit(cache=True)
def _adapt(x, k, j, k_e, par, phi, n2, n3, u, out, col):
    """Eq. (6.6) for follower ``k``, vehicle ``j``, given ``K e_k``: ``u_k = B_0^T xi_k x_k + phi K e_k`` into
    ``u`` and ``xi_k' = rho x_k^T B_0 K e_k`` into ``out``; ``1 / tau0`` and ``rho`` read at column ``col``
    (``k``, or 0 where every follower's are the same); ``n2``, ``n3`` are ``2 n`` and ``3 n``, all unsigned."""
    a_b0 = x[n2 + j] * par[INV_TAU0, col]
    u[j] = x[n3 + k] * a_b0 + phi * k_e
    out[n3 + k] = par[RHO, col] * (a_b0 * k_e)


@njit(cache=True)
def _law(t, x, s, links, par, fol, phi, u, out, step, klo, khi):
    """The command of every follower ``k`` in ``[klo, khi)`` into ``u`` and its coupling weight's rate into
    ``out``, Eq. (6.6), (6.11).

    ``K e_i = sum_j a_ij (s_i - s_j)`` with ``s`` (n,) each vehicle's
    ``K (x_j - d_j)``, read for the followers in range and their senders; a
    held packet is projected as its sender's platoon projects it, moved on by
    its age first when the channel extrapolates.
    ``step`` is 1, or 0 where every follower has the same ``1 / tau0`` and ``rho``: their columns are
    read at ``k * step``, which then stays one cached entry instead of a stream.
    """
    ptr, src, w, packets, stamp, extra, single = links
    n = par.shape[1]
    n2, n3, one = np.uint64(2 * n), np.uint64(3 * n), np.uint64(1)
    # Vehicle indices read from arrays are taken unsigned: a signed one costs a test for a negative
    # (wrap-around) index at every gather, a quarter of this loop's time here. So are the followers', which
    # start at klo, not at 0.
    klo, khi, step = np.uint64(klo), np.uint64(khi), np.uint64(step)
    if packets.shape[0] == 0 and single:
        # One link per follower, the k-th (predecessor following): the same sum without the loop over
        # links, 4.0 to 2.8 ns a follower at 1,000 vehicles here.
        for k in range(klo, khi):
            j = np.uint64(fol[k])
            acc = 0.0
            acc += w[k] * (s[j] - s[np.uint64(src[k])])
            _adapt(x, k, j, acc, par, phi, n2, n3, u, out, k * step)
        return
    if packets.shape[0] == 0:
        for k in range(klo, khi):
            j = np.uint64(fol[k])
            s_i = s[j]
            acc = 0.0
            for e in range(ptr[k], ptr[k + one]):
                acc += w[e] * (s_i - s[np.uint64(src[e])])
            _adapt(x, k, j, acc, par, phi, n2, n3, u, out, k * step)
        return
    for k in range(klo, khi):
        j = np.uint64(fol[k])
        s_i = s[j]
        acc = 0.0
        for e in range(ptr[k], ptr[k + one]):
            m = np.uint64(src[e])
            pe, ve, ae = packets[e, 0], packets[e, 1], packets[e, 2]
            if extra:
                age = t - stamp[e]
                pe = pe + age * (ve + 0.5 * age * ae)
                ve = ve + age * ae
            acc += w[e] * (s_i - (par[K_P, m] * pe + par[K_V, m] * ve + par[K_A, m] * ae + par[BIAS, m]))
        _adapt(x, k, j, acc, par, phi, n2, n3, u, out, k * step)


@njit(cache=True)
def _rates(t, u0, x, out, model, links, modes, s, u, extra, part):
    """dy/dt at law time ``t`` [s] and leader input ``u0`` [m/s^2] of the state ``x``, into ``out``, for the
    vehicles ``part[0]`` to ``part[1]`` (their followers ``part[2]`` to ``part[3]`` and leaders ``part[4]`` to
    ``part[5]`` in ``model``'s roles; :attr:`PlatoonKernel.whole`, or one of :func:`chunks`).

    ``extra`` (n,) [m/s^2] is added to every vehicle's command before the
    bridge's modes and the limits (an agent's input on top of the leader's
    w_0 and the followers' law; empty: none). ``s``, ``u`` (n,) are scratch:
    ``s``'s entries of the part are computed here, those of the senders
    outside it read as they are. ``model``, ``links`` and ``modes`` are
    :attr:`PlatoonKernel.model`, :func:`link_arrays` and
    :attr:`Supervision.arrays` (no columns: every member on the law; with
    columns the part is every vehicle). Each pass is a plain loop over
    contiguous arrays where it can be, which the compiler vectorises; only
    the sum over the links gathers. Returns the first vehicle whose command
    or engine force a limit changed, -1 if none.
    """
    par, leaders, fol, limited, phi, (same_gains, same_rates, same_limits) = model
    n = par.shape[1]
    # Unsigned, and so every index built from them: a signed index the compiler cannot prove not negative (the
    # part starts at lo, not at 0) costs a test for wrapping around at every read, and the loops stop
    # vectorising (twice as long at 100,000 vehicles).
    lo, hi, n1, n2 = np.uint64(part[0]), np.uint64(part[1]), np.uint64(n), np.uint64(2 * n)
    # Constants every vehicle shares are read once, not streamed: at 100,000 vehicles the kernel is bound by
    # what it streams, and the law's usual design gives every vehicle the same gains, rates and limits.
    if same_gains:
        k_p, k_v, k_a = par[K_P, 0], par[K_V, 0], par[K_A, 0]
        for j in range(lo, hi):
            s[j] = k_p * x[j] + k_v * x[n1 + j] + k_a * x[n2 + j] + par[BIAS, j]
    else:
        for j in range(lo, hi):
            s[j] = par[K_P, j] * x[j] + par[K_V, j] * x[n1 + j] + par[K_A, j] * x[n2 + j] + par[BIAS, j]
    for r in range(part[4], part[5]):
        u[leaders[r]] = u0
    _law(t, x, s, links, par, fol, phi, u, out, 0 if same_rates else 1, part[2], part[3])
    if extra.size:
        for j in range(lo, hi):
            u[j] += extra[j]
    if modes[0].shape[1] > 0:
        _supervise(t, x, u, out, par, fol, modes[0], modes[1])
    # Counted, not the first one kept: a running "first" index keeps the compiler from vectorising the
    # loop (6 ns a vehicle here against 2.5).
    changed = 0
    if not limited:
        # Eq. (6.2) unclipped cancels Eq. (6.1)'s drag exactly: tau a' + a = c (module docstring). Taken so,
        # the loop reads 4 of the vehicles' constants instead of 12 (2 with shared limits); it is bound by those
        # reads.
        if same_limits:
            u_min, u_max = par[U_MIN, 0], par[U_MAX, 0]
            for j in range(lo, hi):
                c = _clip(u[j], u_min, u_max, par[JERK_BAND, j], x[n2 + j])
                changed += c != u[j]
                _lag(x, out, par, j, n1, n2, c)
        else:
            for j in range(lo, hi):
                c = _limit(par, j, u[j], x[n2 + j])
                changed += c != u[j]
                _lag(x, out, par, j, n1, n2, c)
        return _first_limited(x, u, par, limited, part[0], part[1]) if changed else -1
    for j in range(lo, hi):
        v, a = x[n1 + j], x[n2 + j]
        # The limits, Eq. (6.2) clipped to the engine's forces, then Eq. (6.1).
        c = _limit(par, j, u[j], a)
        b = _engine_force(par, j, c, v, a)
        f = min(max(b, par[F_MIN, j]), par[F_MAX, j])
        changed += (f != b) + (c != u[j])
        out[j] = v
        out[n1 + j] = a
        drift = -(a + par[HALF_K, j] * v * v + par[D_M, j]) * par[INV_TAU, j] - par[K_AERO, j] * v * a
        out[n2 + j] = drift + f * par[INV_TAU_MASS, j]
    return _first_limited(x, u, par, limited, part[0], part[1]) if changed else -1


@njit(cache=True)
def _first_limited(x, u, par, limited, lo, hi):
    """The first vehicle from ``lo`` to ``hi`` whose command ``u`` or engine force a limit changes at the state
    ``x``, -1 if none (the test of :func:`_rates`, run again vehicle by vehicle where it counted one)."""
    n = par.shape[1]
    for j in range(lo, hi):
        v, a = x[n + j], x[2 * n + j]
        c = _limit(par, j, u[j], a)
        if c != u[j]:
            return j
        b = _engine_force(par, j, c, v, a)
        if limited and min(max(b, par[F_MIN, j]), par[F_MAX, j]) != b:
            return j
    return -1


@njit(cache=True)
def fastest(x, scale):
    """The index of the largest ``|x_k| scale_k``, the first of them (or the first NaN) as ``np.argmax`` takes it:
    one call where the numpy expression takes three, asked before every ETDRK4 step."""
    best, worst = 0, -np.inf
    for k in range(x.size):
        rate = abs(x[k]) * scale[k]
        if rate != rate:
            return k
        if rate > worst:
            best, worst = k, rate
    return best


@njit(cache=True)
def too_fast(xi, scale, h, most):
    """The weight whose ``h |xi_k| scale_k`` is the largest (:func:`fastest`) where it passes ``most``, -1 where
    none does: the rule of ETDRK4's check before a step, shared by the numpy path's check
    (:meth:`platoon.apps.platoon.linear.ExponentialSplit._fast`) and the compiled standing step."""
    if xi.size == 0:
        return -1
    k = fastest(xi, scale)
    return -1 if h * (abs(xi[k]) * scale[k]) <= most else k


@njit(cache=True)
def _pole_bound(xi, bound, floor):
    """:meth:`ClosedLoopBound.__call__` at weights ``xi`` [rad/s]; ``bound`` rows: base, slope, radius."""
    worst = -np.inf
    for k in range(xi.size):
        worst = max(worst, bound[1, k] * xi[k] + bound[0, k])
    reach = 0.0
    for k in range(xi.size):
        c = bound[1, k] * xi[k] + bound[0, k]
        r = bound[2, k]
        # A disc centred right of the axis counts with what it reaches across it (ClosedLoopBound.reach).
        reach = max(reach, r - c) if worst <= 0 or c <= 0 else max(reach, np.sqrt(max(r * r - c * c, 0.0)))
    return max(floor, reach)


@njit(cache=True)
def _grid(t, target, h):
    """Start and length [s] of every RK4 step from ``t`` to ``target``, as :func:`_rk4_steps` takes them."""
    count, x = 0, t
    while x < target:
        dt = target - x if target - x < h * (1 + 1e-9) else h
        x = target if dt != h else x + h
        count += 1
    starts, lengths = np.empty(count), np.empty(count)
    x = t
    for q in range(count):
        dt = target - x if target - x < h * (1 + 1e-9) else h
        starts[q], lengths[q] = x, dt
        x = target if dt != h else x + h
    return starts, lengths


@njit(cache=True)
def _regions(part, n):
    """The part's entries of the state as ``[start, end)`` pairs, (4, 2) unsigned: its vehicles' positions,
    speeds and accelerations, and its followers' weights (every index unsigned, as in :func:`_rates`)."""
    lo, hi, klo, khi = part[0], part[1], part[2], part[3]
    return np.array([[lo, hi], [n + lo, n + hi], [2 * n + lo, 2 * n + hi], [3 * n + klo, 3 * n + khi]], np.uint64)


@njit(cache=True)
def _towards(stage, k, w, y, regions):
    """``stage = y + w k`` on the ``regions`` of the state."""
    for r in range(4):
        for x in range(regions[r, 0], regions[r, 1]):
            stage[x] = k[x] * w + y[x]


@njit(cache=True)
def _sum_stages(y, k1, k2, k3, k4, sixth, regions):
    """RK4's update of ``y`` from its stages on the ``regions`` of the state."""
    for r in range(4):
        for x in range(regions[r, 0], regions[r, 1]):
            y[x] += ((k2[x] + k3[x]) * 2.0 + k1[x] + k4[x]) * sixth


@njit(cache=True)
def _advance(y, lengths, tl, u0, limit, bound, floor, model, links, modes, extra, work, scratch, parts):
    """RK4 steps of ``lengths`` [s] in place on ``y``, each at law times ``tl`` and leader inputs ``u0`` (steps, 3).

    Stops before a step whose length times the pole bound passes ``limit``; returns the steps taken. The
    stages are summed as :func:`platoon.core.integrate._rk4_steps` sums them. ``work`` (5, y.size) and
    ``scratch`` (5, n) hold the stages, and each stage's ``s`` and the commands of :func:`_rates`.

    Each step runs its four stages on one part of the vehicles after the other (``parts``, :func:`chunks`),
    while the part's entries stay in the cache: of its senders a part reads only their ``s`` of the stage
    (or held packets, data), and those are in it or in the parts before it, already computed. The same
    operations on every entry as one pass over all vehicles per stage; at 100,000 vehicles that pass streams
    the whole state from memory four times per step.
    """
    n = model[0].shape[1]
    k1, k2, k3, k4, stage = work[0], work[1], work[2], work[3], work[4]
    u = scratch[4]
    regions = np.empty((parts.shape[0], 4, 2), dtype=np.uint64)
    for c in range(parts.shape[0]):
        regions[c] = _regions(parts[c], n)
    for q in range(lengths.size):
        dt = lengths[q]
        if limit < np.inf and dt * _pole_bound(y[3 * n :], bound, floor) > limit:
            return q
        sixth = dt / 6.0
        for c in range(parts.shape[0]):
            part, mine = parts[c], regions[c]
            _rates(tl[q, 0], u0[q, 0], y, k1, model, links, modes, scratch[0], u, extra, part)
            _towards(stage, k1, 0.5 * dt, y, mine)
            _rates(tl[q, 1], u0[q, 1], stage, k2, model, links, modes, scratch[1], u, extra, part)
            _towards(stage, k2, 0.5 * dt, y, mine)
            _rates(tl[q, 1], u0[q, 1], stage, k3, model, links, modes, scratch[2], u, extra, part)
            _towards(stage, k3, dt, y, mine)
            _rates(tl[q, 2], u0[q, 2], stage, k4, model, links, modes, scratch[3], u, extra, part)
            _sum_stages(y, k1, k2, k3, k4, sixth, mine)
    return lengths.size


# Beside its caller: numba's cache sees a change only in the module of the function it caches.
@njit(cache=True)
def _block_products(out, layout, mats, starts, spans, span_starts, vectors, weights, scratch):
    """``out[idx_b] = [M_1 | ... | M_m] [x_1; ...; x_m]`` at the indices of every block ``b`` of every group,
    and ``out[free] = sum_v weights[v] x_v[free]`` (``free`` may be empty).

    ``layout`` is :attr:`platoon.core.expint.BlockLinear.layout`. ``mats`` holds, group after group from
    ``starts`` (G,), each distinct ``[M_1 | ... | M_m]`` transposed (m d rows of d: one kind of
    :attr:`platoon.core.expint.StepCoefficients.flat`), so that a loop runs down one of its columns;
    ``spans`` from ``span_starts`` (G,) bound each row's nonzeros and say which rows share them
    (:attr:`platoon.core.expint.StepCoefficients.spans`), and the loop skips the zeros outside.
    ``vectors`` (m, size) are the ``x_v``; ``scratch`` is ``(acc, gathered, single)``, (d, BATCH), (m d,
    BATCH) and (d,) at least for the largest d (:func:`_batch_products`, :func:`_one_block`).
    """
    idx, batches, groups, free = layout
    acc, gathered, single = scratch
    terms = vectors.shape[0]
    for g in range(groups.shape[0]):
        at, blocks, d, first, count, kinds = groups[g]
        # The group's indices and coefficients as arrays of its shapes: read at flat offsets, the compiler
        # tests each index for wrapping around and does not vectorise (2.5 times as long).
        ids = idx[at : at + blocks * d].reshape((blocks, d))
        coef = mats[starts[g] : starts[g] + kinds * terms * d * d].reshape((kinds, terms * d, d))
        bounds = spans[span_starts[g] : span_starts[g] + kinds * terms * d * 3].reshape((kinds, terms * d, 3))
        for k in range(first, first + count):
            entry, size = batches[k, 0], batches[k, 1]
            which = batches[k, 2 : 2 + size]
            if size == 1:
                # A block alone (every block its own matrix, or the last of a kind): a loop over one block
                # at the innermost place would not vectorise; down the column's span does.
                mine = ids[np.uint64(which[0])]
                _one_block(single, coef[entry], bounds[entry], mine, vectors, d)
                for i in range(d):
                    out[np.uint64(mine[i])] = single[i]
                continue
            _batch_products(acc, gathered, coef[entry], bounds[entry], ids, which, vectors, d)
            for j in range(size):
                mine = ids[np.uint64(which[j])]
                for i in range(d):
                    out[np.uint64(mine[i])] = acc[i, j]
    for k in range(free.size):
        f = np.uint64(free[k])
        total = 0.0
        for v in range(terms):
            total += weights[v] * vectors[v, f]
        out[f] = total


@njit(cache=True)
def _one_block(acc, m, span, ids, vectors, d):
    """``acc[:d] = m^T x`` for one block at ``ids``, ``x`` its entries of ``vectors`` one after the other: the
    sums of :func:`_batch_products`, in the same order."""
    for i in range(d):
        acc[i] = 0.0
    for r in range(m.shape[0]):
        # Indices read from arrays are taken unsigned: a signed one costs a test for a negative index.
        x = vectors[r // d, np.uint64(ids[r % d])]
        row = m[r]
        for i in range(np.uint64(span[r, 0]), np.uint64(span[r, 1])):
            acc[i] += row[i] * x


@njit(cache=True)
def _batch_products(acc, gathered, m, span, ids, which, vectors, d):
    """``acc[:d, j] = m^T x_j`` for each block ``which[j]`` that shares ``m``, ``x_j`` its entries of ``vectors``
    one after the other.

    Every row of ``m`` is read once for the whole batch: the blocks' entries are gathered into ``gathered``
    (a row per row of ``m``) and the innermost loop runs over the blocks, which the compiler vectorises.
    Rows that share a span (``span[r, 2]``) are added in one pass, one after the other into each sum: the
    sums are taken in the order of the rows, as one block at a time takes them.
    """
    size = which.size
    for r in range(m.shape[0]):
        v, c = r // d, r % d
        row = gathered[r]
        for j in range(size):
            # Indices read from arrays are taken unsigned: a signed one costs a test for a negative index.
            row[j] = vectors[v, np.uint64(ids[np.uint64(which[j]), c])]
    for i in range(d):
        for j in range(size):
            acc[i, j] = 0.0
    r = 0
    while r < m.shape[0]:
        lo, hi = np.uint64(span[r, 0]), np.uint64(span[r, 1])
        if span[r, 2] >= 3:
            m0, m1, m2 = m[r], m[r + 1], m[r + 2]
            x0, x1, x2 = gathered[r], gathered[r + 1], gathered[r + 2]
            for i in range(lo, hi):
                c0, c1, c2 = m0[i], m1[i], m2[i]
                out = acc[i]
                for j in range(size):
                    out[j] = ((out[j] + c0 * x0[j]) + c1 * x1[j]) + c2 * x2[j]
            r += 3
        else:
            m0, x0 = m[r], gathered[r]
            for i in range(lo, hi):
                c0 = m0[i]
                out = acc[i]
                for j in range(size):
                    out[j] += c0 * x0[j]
            r += 1


@njit(cache=True)
def _stage(out, shift, layout, mats, starts, spans, span_starts, vectors, weights, scratch):
    """``out = shift + [M_1 | ...] [x_1; ...]`` over the blocks of ``layout`` and their free rows
    (:func:`_block_products`)."""
    _block_products(out, layout, mats, starts, spans, span_starts, vectors, weights, scratch)
    for i in range(out.size):
        out[i] += shift[i]


@njit(cache=True)
def _add(x, rows, k):
    """``x += rows[k]`` where ``rows`` has that row."""
    if k < rows.shape[0]:
        for i in range(x.size):
            x[i] += rows[k, i]


@njit(cache=True)
def _etdrk4(u, h, tl, u0, model, links, modes, extra, whole, scratch, layout, coefs, corrections, work):
    """One ETDRK4 step of ``h`` [s] from ``u`` into ``work[13]``, as :func:`platoon.core.expint.etdrk4_step` takes
    it on :func:`_rates` at law times ``tl`` (3,) [s] and leader inputs ``u0`` (3,) [m/s^2] (the step's start,
    middle and end); returns the first vehicle a limit changed in an evaluation, -1 if none.

    ``layout`` is :attr:`platoon.core.expint.BlockLinear.layout`; ``coefs`` its coefficients as
    :class:`platoon.core.expint.StepCoefficients` lays them out, ``(flat, starts, spans, span_starts)``;
    ``corrections`` (3, u.size) what the held packets' forcing adds to the three stages
    (:func:`platoon.core.expint.forcing_corrections`), or (0, u.size) with none; ``whole`` every vehicle as one
    part of :func:`_rates` (:attr:`PlatoonKernel.whole`); ``work`` (14, u.size) scratch.
    Every operation is the numpy path's, in its order, except the block products' sums.
    """
    s, uu = scratch[0], scratch[1]
    (q, half, full), starts, (sq, shalf, sfull), span_starts = coefs
    groups = layout[2]
    d = max(groups[:, 2].max(), 1) if groups.shape[0] else 1
    width = layout[1].shape[1] - 2
    products = (np.empty((d, width)), np.empty((3 * d, width)), np.empty(d))
    # Each product's weights on the free rows, where L = 0: Q = h/2, [E_2 | Q] = [1 | h/2], phi_k = 1 / k!.
    weights = np.zeros((4, 3))
    weights[0, 0] = 0.5 * h
    weights[1, 0] = weights[2, 0] = weights[3, 0] = 1.0
    weights[1, 1] = weights[2, 1] = 0.5 * h
    weights[3, 1], weights[3, 2] = 0.5, 1.0 / 6.0
    f_u, x1, f_a, x2, g2, w1, w2, w3 = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7]
    a, b, c, f_b, f_c, out = work[8], work[9], work[10], work[11], work[12], work[13]
    limited = np.empty(4, dtype=np.int64)
    limited[0] = _rates(tl[0], u0[0], u, f_u, model, links, modes, s, uu, extra, whole)
    _stage(a, u, layout, q, starts[:, 0], sq, span_starts[:, 0], work[0:1], weights[0], products)  # a = u + Q f(u)
    _add(a, corrections, 0)
    limited[1] = _rates(tl[1], u0[1], a, f_a, model, links, modes, s, uu, extra, whole)
    for i in range(u.size):
        x1[i] = u[i] - a[i]
    # b = a + E_2 (u - a) + Q f(a)
    _stage(b, a, layout, half, starts[:, 1], shalf, span_starts[:, 1], work[1:3], weights[1], products)
    _add(b, corrections, 1)
    limited[2] = _rates(tl[1], u0[1], b, f_b, model, links, modes, s, uu, extra, whole)
    # c = (2b - u) + E_2 (a - (2b - u)) + Q (2 f(b) - f(u)), the shift 2b - u held in out
    for i in range(u.size):
        out[i] = 2.0 * b[i] - u[i]
        x2[i] = a[i] - out[i]
        g2[i] = 2.0 * f_b[i] - f_u[i]
    _stage(c, out, layout, half, starts[:, 1], shalf, span_starts[:, 1], work[3:5], weights[2], products)
    _add(c, corrections, 2)
    limited[3] = _rates(tl[2], u0[2], c, f_c, model, links, modes, s, uu, extra, whole)
    # The update, c + phi1 w_1 + phi2 w_2 + phi3 w_3 (platoon.core.expint, module doc)
    for i in range(u.size):
        f_ab = f_a[i] + f_b[i]
        ab = a[i] + b[i]
        w1[i] = 3.0 * u[i] - 2.0 * ab + c[i] + h * f_u[i]
        w2[i] = 4.0 * (ab - u[i] - c[i]) + h * (2.0 * f_ab - 3.0 * f_u[i] - f_c[i])
        w3[i] = 4.0 * h * (f_u[i] - f_ab + f_c[i])
    _stage(out, c, layout, full, starts[:, 2], sfull, span_starts[:, 2], work[5:8], weights[3], products)
    for k in limited:
        if k >= 0:
            return k
    return -1


STOOD, TOO_FAST, NON_FINITE = -1, -2, -3
"""What :func:`_standing_etdrk4` says of its step besides a vehicle whose limit bound: it stands, it was not taken
(the explicit part too fast for it), its state is not finite."""


@njit(cache=True)
def _standing_etdrk4(
    u, t, h, last, steps, tl, u0, model, links, modes, extra, whole, scratch, layout, coefs, work, at, slope, most
):
    """:func:`_etdrk4` (no forcing) from ``t`` [s] where its step stands as it is, with what it says of it:
    :data:`TOO_FAST` without taking it where :func:`too_fast` finds a weight of ``u[at:at + slope.size]`` too
    fast for it, the first vehicle a limit changed,
    :data:`NON_FINITE` where the new state has a non-finite entry, else :data:`STOOD` and the new state in an
    array of its own (empty with any other answer).

    ``steps`` is the leader input's ``(times, values)`` where it is piecewise constant
    (:attr:`platoon.core.signals.PiecewiseConstant.steps`): the law times ``tl`` (3,) [s], the step's start,
    middle and end, none past ``last``, and the inputs there ``u0`` (3,) [m/s^2] are then written here; with
    empty ``times`` and ``values`` they are the caller's.
    """
    times, values = steps
    if values.size:
        tl[0], tl[1], tl[2] = min(t, last), min(t + 0.5 * h, last), min(t + h, last)
        for k in range(3):
            u0[k] = values[np.searchsorted(times, tl[k], side="right")]
    nothing = np.empty(0)
    if too_fast(u[at : at + slope.size], slope, h, most) >= 0:
        return TOO_FAST, nothing
    corrections = np.empty((0, u.size))
    first = _etdrk4(u, h, tl, u0, model, links, modes, extra, whole, scratch, layout, coefs, corrections, work)
    if first >= 0:
        return first, nothing
    out = work[13]
    for i in range(out.size):
        if not np.isfinite(out[i]):
            return NON_FINITE, nothing
    return STOOD, out.copy()


def link_arrays(table: LinkTable) -> tuple:
    """The kernel's view of a :class:`LinkTable`, and whether every follower has exactly one link."""
    single = bool(np.array_equal(table.ptr, np.arange(table.ptr.size)))
    return table.ptr, table.src, table.w, table.packets, table.stamp, table.extrapolate, single


CHUNK = 2048
"""[vehicles] About how many vehicles each part of an RK4 step's stages holds (:func:`_advance`): their entries
of the state, the stages and the constants stay in a core's cache through the four stages."""


def chunks(kernel: PlatoonKernel, links: tuple, supervised: bool, size: int) -> np.ndarray:
    """The parts an RK4 step runs its stages on one after the other, (C, 6) int64 rows of :func:`_rates`'s
    ``part``: vehicles ``[lo, hi)``, their followers and leaders.

    A part ends where every link into the vehicles before the end comes from a vehicle before it, so that each
    stage finds its senders' projections computed: a platoon that follows predecessors listed ahead of it
    splits about every ``size`` vehicles, a bidirectional one not at all. Held V2V packets are data, not the
    senders' stages: any end holds. With the bridge's modes (``supervised``) the whole fleet is one part.
    """
    n, fol, leaders = kernel.par.shape[1], kernel.followers, kernel.leaders
    # The cheap tests first: with V2V on SUMO a new piece, and so this call, comes at every SUMO step.
    if supervised or n <= size or not (np.all(np.diff(fol) > 0) and np.all(np.diff(leaders) > 0)):
        return kernel.whole[None, :]
    ptr, src, _, packets = links[:4]
    if packets.shape[0]:
        ends = np.arange(1, n)
    else:
        # A link from sender s to a receiver r < s rules out every end b with r < b <= s: count, per b, the
        # links whose span covers it (a difference array, two bincounts), and keep the ends none covers.
        receiver = np.repeat(fol, np.diff(ptr))
        forward = src > receiver
        opened = np.bincount(receiver[forward] + 1, minlength=n + 1)
        closed = np.bincount(src[forward] + 1, minlength=n + 1)
        ends = np.flatnonzero(np.cumsum(opened - closed)[1:n] == 0) + 1
    bounds = [0]
    while (k := np.searchsorted(ends, bounds[-1] + size)) < ends.size and n - bounds[-1] > size:
        bounds.append(int(ends[k]))
    bounds.append(n)
    lo, hi = np.array(bounds[:-1]), np.array(bounds[1:])
    rows = [lo, hi, *(np.searchsorted(roles, edge) for roles in (fol, leaders) for edge in (lo, hi))]
    return np.stack(rows, axis=1).astype(np.int64)


@dataclass(frozen=True)
class PlatoonKernel:
    """What the kernel reads of one run, laid out once: vehicles, limits, the leaders' input and the law.

    Attributes
    ----------
    par : (COLUMNS, n) ndarray
        One row per constant (rows :data:`HALF_K` ... :data:`BIAS` per
        vehicle): Eq. (6.1), (6.2) constants ``sigma phi c_d / 2m``,
        ``sigma phi c_d / m``, ``d_m / m``, ``1 / tau``, ``1 / (tau m)``,
        ``m``, ``sigma phi c_d / 2``, ``tau sigma phi c_d``, ``d_m``; force
        limits [N]; command limits [m/s^2]; the projection ``k_p, k_v, k_a,
        b``; then per follower (the first N columns) ``1 / tau0`` and
        ``rho`` (Eq. (6.6)).
    leaders, followers : ndarray of int64
        Vehicle indices.
    limited : bool
        Whether any force limit is finite.
    phi : float
        Coupling gain varphi.
    leader_input : Signal
        w_0(t) [m/s^2], Eq. (6.20).
    """

    par: np.ndarray
    leaders: np.ndarray
    followers: np.ndarray
    limited: bool
    phi: float
    leader_input: Signal
    _buffers: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def model(self) -> tuple:
        """What :func:`_rates` reads, in its order: the constants, roles, whether a force limit is finite,
        varphi, and whether every vehicle shares its projection gains ``k_p, k_v, k_a``, every follower its
        ``1 / tau0`` and ``rho``, and every vehicle its acceleration limits (:attr:`shared`)."""
        return self.par, self.leaders, self.followers, self.limited, self.phi, self.shared

    @cached_property
    def shared(self) -> tuple[bool, bool, bool]:
        """Whether the projection gains, the law's rates and the acceleration limits are each the same for all."""
        par, followers = self.par, self.followers.size

        def same(rows: slice, columns: int) -> bool:
            block = par[rows, :columns]
            return bool(np.all(block == block[:, :1]))

        n = par.shape[1]
        return same(slice(K_P, K_A + 1), n), same(slice(INV_TAU0, RHO + 1), followers), same(slice(U_MIN, U_MAX + 1), n)

    @cached_property
    def leader_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """The leader input's ``(times, values)`` where it is piecewise constant with scalar values
        (:attr:`platoon.core.signals.PiecewiseConstant.steps`), for a compiled step to look its values up;
        two empty arrays for any other signal, which is evaluated in Python."""
        steps = getattr(self.leader_input, "steps", None)
        return steps if steps is not None else (np.zeros(0), np.zeros(0))

    @cached_property
    def whole(self) -> np.ndarray:
        """Every vehicle as one part of :func:`_rates`: ``[0, n, 0, followers, 0, leaders]``."""
        return np.array([0, self.par.shape[1], 0, self.followers.size, 0, self.leaders.size], dtype=np.int64)

    def buffer(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """Scratch of ``shape`` that every piece of the run shares, made once (its contents carry nothing from
        call to call): fresh arrays of a large platoon cost page faults at every piece and record (1.9 ms a call
        at 10,000 vehicles here, a quarter of ten RK4 steps; at most 0.02 ms a SUMO step at 1,000)."""
        buf = self._buffers.get(name)
        if buf is None or buf.shape != shape:
            buf = self._buffers[name] = np.empty(shape)
        return buf

    @classmethod
    def build(
        cls,
        fleet: Fleet,
        limits: CommandLimits,
        leaders: np.ndarray,
        followers: np.ndarray,
        law: AdaptiveLawArrays,
        leader_input: Signal,
    ) -> PlatoonKernel:
        """Lay out a run's fleet, limits and designed law."""
        n = fleet.mass.size
        par = np.zeros((COLUMNS, n))
        par[:MECH] = [*fleet.coefficients[:5], fleet.mass, *fleet.coefficients[5:]]
        par[MECH] = fleet.mechanical_drag
        par[F_MIN], par[F_MAX] = fleet.force_min, fleet.force_max
        par[U_MIN], par[U_MAX], par[JERK_BAND] = limits.min_accel, limits.max_accel, limits.jerk_band
        par[K_P : BIAS + 1] = law.projection
        par[INV_TAU0, : followers.size], par[RHO, : followers.size] = law.inv_tau0, law.rho
        return cls(
            par, leaders.astype(np.int64), followers.astype(np.int64), bool(fleet.limited), float(law.phi), leader_input
        )


@dataclass(frozen=True)
class Supervision:
    """The SUMO bridge's modes as the kernel reads them; they change only at an observation.

    Attributes
    ----------
    rows : (ROWS, n) ndarray
        Per member, rows :data:`OFF` ... :data:`ALLOWED`: off the law
        (fallback or closing, 1.0) or not (0.0), closing or not, the time
        [s], acceleration [m/s^2], gap [m] and gap rate [m/s] at its last
        switch, its radar's last gap [m], the speed ahead then [m/s] and its
        own position then [m], its ACC headway [s], its formation gap
        ``FORMATION_0 + FORMATION_1 v`` [m] (front gap less the length
        ahead); for a leader the road caps, 1.0 in ``CAPPED``, whether it is
        behind its reference speed, that speed and the allowed speed [m/s]
        (:class:`platoon.backends.sumo.limits.SpeedGovernor`).
    knobs : (KNOBS,) ndarray
        :data:`RADAR_T` ... :data:`RESUME_ACCEL`: when the radar was read [s],
        the ACC's standstill gap [m], gains [1/s^2, 1/s] and command limits
        [m/s^2], ``fallback.blend_time`` and ``fallback.close_time`` [s], the
        road's ``speed_gain`` [1/s] and ``resume_accel`` [m/s^2].
    """

    rows: np.ndarray
    knobs: np.ndarray

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """What :func:`_rates` reads."""
        return self.rows, self.knobs


LAW_ALONE = Supervision(np.zeros((ROWS, 0)), np.zeros(KNOBS))
"""Every member on the law: nothing to supervise."""


class CompiledPiece:
    """The right-hand side on one piece of time, compiled; whole RK4 steps on it in one call.

    Parameters
    ----------
    kernel
        The run's layout.
    table
        The links in force and what they deliver.
    last
        The last instant of the piece [s]: signals are read no later (right-continuous at its end).
    bound
        Returns the controller's pole bound under the piece's graph; called by the first :meth:`advance`
        with sub-steps.
    supervision
        The SUMO bridge's modes over the piece.
    extra
        (n,) [m/s^2] added to every vehicle's command before the limits, read at every evaluation (an
        agent's input, which its owner overwrites in place between advances); None adds nothing.
    """

    def __init__(
        self,
        kernel: PlatoonKernel,
        table: LinkTable,
        last: float,
        bound: Callable[[], ClosedLoopBound],
        supervision: Supervision = LAW_ALONE,
        extra: np.ndarray | None = None,
    ) -> None:
        self.kernel, self.last = kernel, last
        self._links = link_arrays(table)
        self._bound = bound
        self._modes = supervision.arrays
        self._extra = np.zeros(0) if extra is None else extra
        self._clipped = -1
        self._scratch = kernel.buffer("scratch", (2, kernel.par.shape[1]))

    def __call__(self, t: float, y: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """dy/dt at ``(t, y)``, :data:`platoon.core.integrate.RHS`."""
        out = np.empty_like(y) if out is None else out
        tl, kernel = min(t, self.last), self.kernel
        u0 = float(np.asarray(kernel.leader_input.value(tl)).ravel()[0])
        s, u = self._scratch
        first = _rates(tl, u0, y, out, kernel.model, self._links, self._modes, s, u, self._extra, kernel.whole)
        if first >= 0 and self._clipped < 0:
            self._clipped = first
        return out

    @cached_property
    def _parts(self) -> np.ndarray:
        """The parts :meth:`advance`'s RK4 steps run on (:func:`chunks`), found on its first call."""
        return chunks(self.kernel, self._links, self._modes[0].shape[1] > 0, CHUNK)

    def restart(self, last: float) -> None:
        """Serve a later piece of time, whose last instant is ``last`` [s], under the same links and modes: what
        the kernel reads of them is laid out once, and a SUMO bridge's steady step needs no new piece."""
        self.last, self._clipped = last, -1

    def limited(self) -> int:
        """The first vehicle a limit changed the command or force of in an evaluation since the last call,
        -1 if none (:meth:`advance` does not count)."""
        first, self._clipped = self._clipped, -1
        return first

    def advance(self, t: float, y: np.ndarray, target: float, h: float, substeps: Substeps | None) -> tuple[float, int]:
        """RK4 steps of ``h`` [s] from ``t`` towards ``target`` in place on ``y``, as far as the pole bound allows.

        Returns the time reached [s] (``target``, or the start of the first
        step ``substeps`` would split) and the right-hand side evaluations.
        """
        starts, lengths = _grid(t, target, h)
        tl = np.minimum(np.stack([starts, starts + 0.5 * lengths, starts + lengths], axis=1), self.last)
        u0 = np.asarray(self.kernel.leader_input.value(tl), float).reshape(tl.shape)
        if substeps is None:
            limit, rows, floor = np.inf, np.zeros((3, 0)), 0.0
        else:
            bound = self._bound()
            limit, rows, floor = substeps.limit, bound.rows, bound.floor
        work = self.kernel.buffer("rk4", (5, y.size))
        scratch = self.kernel.buffer("rk4 scratch", (5, self.kernel.par.shape[1]))
        model, links, modes, extra = self.kernel.model, self._links, self._modes, self._extra
        done = _advance(y, lengths, tl, u0, limit, rows, floor, model, links, modes, extra, work, scratch, self._parts)
        if done and substeps is not None:
            substeps.settle()
        return (target if done == lengths.size else float(starts[done])), 4 * done

    def _law_inputs(self, t: float, h: float, evaluate: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """An ETDRK4 step's law times from ``t`` [s] over ``h`` [s], its start, middle and end, none past the
        piece's last instant, and the leader's input there [m/s^2], each (3,) in the run's scratch (the step
        reads them and keeps neither); with ``evaluate`` False left for the compiled step to fill."""
        kernel, last = self.kernel, self.last
        tl, u0 = kernel.buffer("law times", (3,)), kernel.buffer("leader inputs", (3,))
        if evaluate:
            tl[:] = min(t, last), min(t + 0.5 * h, last), min(t + h, last)
            u0[:] = np.asarray(kernel.leader_input.value(tl), float).reshape(3)
        return tl, u0

    def etdrk4(
        self, layout: tuple[np.ndarray, ...], t: float, u: np.ndarray, coef, corrections: np.ndarray | None = None
    ) -> np.ndarray:
        """One ETDRK4 step from ``(t, u)`` compiled whole (:data:`platoon.core.expint.Step`) on a linear part of
        dense blocks laid out as ``layout`` (:attr:`platoon.core.expint.BlockLinear.layout`), its coefficients
        ``coef``, what a forcing adds to its stages ``corrections`` (:func:`platoon.core.expint.forcing_corrections`;
        None: no forcing); a limit that changed a command is noted for :meth:`limited`."""
        h, kernel = coef.h, self.kernel
        tl, u0 = self._law_inputs(t, h)
        work = kernel.buffer("etdrk4", (14, u.size))
        model, links, modes, extra = kernel.model, self._links, self._modes, self._extra
        corr = kernel.buffer("no corrections", (0, u.size)) if corrections is None else corrections
        lay = (coef.flat, coef.starts, coef.spans, coef.span_starts)
        first = _etdrk4(u, h, tl, u0, model, links, modes, extra, kernel.whole, self._scratch, layout, lay, corr, work)
        if first >= 0 and self._clipped < 0:
            self._clipped = first
        return work[13].copy()

    def standing_etdrk4(
        self, layout: tuple[np.ndarray, ...], t: float, u: np.ndarray, coef, slope: np.ndarray, most: float
    ) -> np.ndarray | None:
        """:meth:`etdrk4` with no forcing where its step stands as it is, and None where it does not: the
        coupling weights too fast for it (``h |xi_k| slope_k`` above ``most``, the weights' entries of ``u``
        right after the vehicles' ``[p, v, a]``), a limit that changed a command, a non-finite state. Nothing
        is noted for :meth:`limited`: a caller handed None takes the step again the general way."""
        h, last = coef.h, self.last
        kernel = self.kernel
        steps = kernel.leader_steps
        # A piecewise-constant input is looked up inside the call: no numpy call for it after SUMO's step.
        tl, u0 = self._law_inputs(t, h, evaluate=not steps[1].size)
        work = kernel.buffer("etdrk4", (14, u.size))
        lay = (coef.flat, coef.starts, coef.spans, coef.span_starts)
        args = (kernel.model, self._links, self._modes, self._extra, kernel.whole, self._scratch, layout, lay, work)
        said, y = _standing_etdrk4(u, t, h, last, steps, tl, u0, *args, 3 * kernel.par.shape[1], slope, most)
        return y if said == STOOD else None
