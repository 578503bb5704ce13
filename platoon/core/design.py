"""Gain design: Riccati equations, input-matrix complements, formation feasibility.

Plain ndarray functions returning tuples, in the manner of python-control's
``lqr``. The thesis writes state feedback as ``u = K x`` with
``K = -R^{-1} B^T P``, so ``K`` here carries the minus sign.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from platoon.errors import DesignError, FeasibilityError


def _as_matrix(name: str, value: np.ndarray | list, ndim: int = 2) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and ndim == 2:
        arr = arr.reshape(-1, 1)
    if arr.ndim != ndim or not np.all(np.isfinite(arr)):
        raise DesignError(f"{name} must be a finite {ndim}-D array, got shape {arr.shape}")
    return arr


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Solve the continuous ARE and return the thesis's feedback gain.

    .. math:: A^T P + P A + Q - P B R^{-1} B^T P = 0, \qquad K = -R^{-1} B^T P

    Eq. (3.15), (4.19) with ``A + B K_1`` as ``A``, (5.68), and (6.7) with
    ``Q = gamma I`` and ``R = 1``.

    Parameters
    ----------
    A : (n, n) array_like
    B : (n, m) array_like
    Q : (n, n) array_like, symmetric positive semi-definite
    R : (m, m) array_like, symmetric positive definite

    Returns
    -------
    K : (m, n) ndarray
        Feedback gain, ``u = K x``.
    P : (n, n) ndarray
        Stabilising solution of the ARE, symmetric positive definite.

    Raises
    ------
    DesignError
        If the shapes disagree or the ARE has no stabilising solution.
    """
    A = _as_matrix("A", A)
    B = _as_matrix("B", B)
    Q = _as_matrix("Q", Q)
    R = _as_matrix("R", np.atleast_2d(R))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise DesignError(f"shapes disagree: A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape}")
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"the Riccati equation has no stabilising solution: {exc}") from exc
    P = 0.5 * (P + P.T)
    K = -np.linalg.solve(R, B.T @ P)
    return K, P


def coupling_matrix(P: np.ndarray, B: np.ndarray, R: np.ndarray) -> np.ndarray:
    r"""Adaptive-law weight matrix :math:`\Gamma = P B R^{-1} B^T P`, Theorem 3.3.1 / 4.3.1.

    Positive semi-definite by construction (ERRATA: the printed Chapter 4
    value has its signs flipped).
    """
    B = _as_matrix("B", B)
    R = np.atleast_2d(np.asarray(R, dtype=float))
    G = P @ B @ np.linalg.solve(R, B.T @ P)
    return 0.5 * (G + G.T)


def input_complements(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Left inverse and left annihilator of a full-column-rank ``B`` (Sec. 3.3).

    Returns
    -------
    B_tilde : (m, n) ndarray
        Moore-Penrose pseudo-inverse, :math:`\tilde B B = I_m`.
    B_bar : (n - m, n) ndarray
        Orthonormal basis of the left null space, :math:`\bar B B = 0`, so
        that :math:`[\tilde B^T, \bar B^T]^T` is non-singular.
    """
    B = _as_matrix("B", B)
    n, m = B.shape
    if np.linalg.matrix_rank(B) != m:
        raise DesignError(f"B must have full column rank {m}, it has rank {np.linalg.matrix_rank(B)}")
    B_tilde = np.linalg.pinv(B)
    B_bar = sla.null_space(B.T).T
    return B_tilde, B_bar.reshape(n - m, n)


def feasibility_residual(A: np.ndarray, B_bar: np.ndarray, h: np.ndarray, h_dot: np.ndarray) -> np.ndarray:
    r"""Residual of the formation feasibility condition, Eq. (3.14) / (4.18).

    .. math:: r_i = \bar B A h_i - \bar B \dot h_i

    Parameters
    ----------
    A : (n, n)
    B_bar : (n - m, n)
    h, h_dot : (..., n)
        Formation offsets and their time derivatives, any leading shape
        (agents, sample times).

    Returns
    -------
    (..., n - m) ndarray
        Zero where the formation is feasible.
    """
    return h @ (B_bar @ A).T - h_dot @ B_bar.T


def check_feasible(
    A: np.ndarray,
    B_bar: np.ndarray,
    h: np.ndarray,
    h_dot: np.ndarray,
    agents: list[str],
    condition: str,
    tol: float = 1e-8,
) -> None:
    """Raise :class:`FeasibilityError` naming the first agent that violates ``condition``.

    ``h`` and ``h_dot`` have shape (agents, samples, n).
    """
    refuse_residual(feasibility_residual(A, B_bar, h, h_dot), h, h_dot, agents, condition, tol=tol)


def refuse_residual(
    residual: np.ndarray,
    h: np.ndarray,
    h_dot: np.ndarray,
    agents: list[str],
    condition: str,
    role: str = "agent",
    hint: str = "the offsets are incompatible with the agent dynamics",
    tol: float = 1e-8,
) -> None:
    """Raise :class:`FeasibilityError` for the first agent whose ``residual`` (agents, ...) is not zero.

    The tolerance is relative to the size of the offsets and their derivatives.
    """
    scale = 1.0 + np.abs(h).max(initial=0.0) + np.abs(h_dot).max(initial=0.0)
    worst = np.abs(residual).reshape(len(agents), -1).max(axis=1, initial=0.0)
    bad = np.flatnonzero(worst > tol * scale)
    if bad.size:
        k = int(bad[0])
        raise FeasibilityError(
            f"formation infeasible: condition {condition} fails for {role} {agents[k]!r} "
            f"(residual {worst[k]:.3g}); {hint}"
        )


def compensation_input(A: np.ndarray, B_tilde: np.ndarray, h: np.ndarray, h_dot: np.ndarray) -> np.ndarray:
    r"""Formation compensation input :math:`\gamma_i = \tilde B \dot h_i - \tilde B A h_i`, Theorem 3.3.1.

    Shapes as in :func:`feasibility_residual`; returns (..., m).
    """
    return h_dot @ B_tilde.T - h @ (B_tilde @ A).T
