"""Fuzzy membership functions and the max-min rule inference of the paper (Sec. III).

Terms are trapezoids ``[a, b, c, d]`` (a triangle has ``b == c``; a shoulder has ``a == b``
or ``c == d``). A rule ``j = (l, m)`` reads "IF the target is in dead-reckoning term ``l``
AND steering sector ``m`` is safe THEN turn ``A_n``" with ``n = rules[l, m]`` and strength
``w = weights[l, m]``, so the relation is ``mu_R(l, m, n) = w`` if ``rules[l, m] == n`` else 0.
Max-min reasoning gives, per active dead-reckoning term ``k``,

    mu_A^k(theta_n) = max_m min[mu_D(phi_k), t(T_m), mu_R(k, m, n)]

and the crisp steering direction is the centre of area over the vertex values theta_n:
``sum_k sum_n theta_n mu_A^k(theta_n) / sum_k sum_n mu_A^k(theta_n)`` (the paper's jograte with
seven or fourteen components), or with ``aggregate="max"`` the max over all rules
``mu_A(theta_n) = max_k mu_A^k(theta_n)`` before the centre of area (the paper's mu_A formula).

Example:
    mu_d = trapezoid(np.radians(20.0), dr_mf)            # (L,) dead-reckoning memberships
    steer, mu_a = infer(mu_d, safety, relation, vertices)
"""

from __future__ import annotations

import numpy as np

from cell.geometry import clamp

__all__ = ["infer", "infer_rows", "rule_relation", "trapezoid"]

_EPS = 1e-12  # denominator below which the centre of area is undefined


def trapezoid(x: np.ndarray | float, mf: np.ndarray) -> np.ndarray:
    """Membership of ``x`` in each trapezoidal term.

    Args:
        x: Scalar or ``(...)`` array of input values.
        mf: ``(T, 4)`` rows ``[a, b, c, d]`` with ``a <= b <= c <= d``. A vertical edge
            (``a == b`` or ``c == d``) gives membership 1 from that point inward.

    Returns:
        ``(..., T)`` memberships in ``[0, 1]``.
    """
    x = np.asarray(x, dtype=np.float64)[..., None]
    a, b, c, d = mf[:, 0], mf[:, 1], mf[:, 2], mf[:, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        rise = np.where(b > a, (x - a) / np.where(b > a, b - a, 1.0), (x >= a) * 1.0)
        fall = np.where(d > c, (d - x) / np.where(d > c, d - c, 1.0), (x <= d) * 1.0)
    return clamp(np.minimum(rise, fall), 0.0, 1.0)


def rule_relation(rules: np.ndarray, weights: np.ndarray, n_out: int) -> np.ndarray:
    """The fuzzy relation ``mu_R(l, m, n)`` of a rule table.

    Args:
        rules: ``(L, M)`` ints, output term per (dead-reckoning term, steering sector).
        weights: ``(L, M)`` rule strengths in ``[0, 1]``.
        n_out: Number of output terms N.

    Returns:
        ``(L, M, N)`` relation: ``weights[l, m]`` where ``rules[l, m] == n``, else 0.
    """
    onehot = np.asarray(rules)[..., None] == np.arange(n_out)
    return np.where(onehot, np.asarray(weights, dtype=np.float64)[..., None], 0.0)


def infer(
    mu_dr: np.ndarray,
    safety: np.ndarray,
    relation: np.ndarray,
    vertices: np.ndarray,
    aggregate: str = "sum_dr_terms",
) -> tuple[float, np.ndarray]:
    """Max-min inference and centre of area over the vertex values.

    Args:
        mu_dr: ``(L,)`` dead-reckoning memberships mu_D(phi_l).
        safety: ``(M,)`` steering sector safeties t(T_m) in ``[0, 1]``.
        relation: ``(L, M, N)`` rule relation from :func:`rule_relation`.
        vertices: ``(N,)`` vertex values theta_n of the output terms (any unit).
        aggregate: ``"sum_dr_terms"`` or ``"max"`` (see the module docstring).

    Returns:
        The crisp output (unit of ``vertices``; 0 when no rule fires) and the ``(L, N)``
        components mu_A^k(theta_n) (for ``"max"`` a ``(1, N)`` row).
    """
    fire = np.minimum(np.minimum(mu_dr[:, None, None], safety[None, :, None]), relation)
    mu_a = fire.max(axis=1)  # (L, N): max over sectors, per dead-reckoning term
    if aggregate == "max":
        mu_a = mu_a.max(axis=0, keepdims=True)
    total = mu_a.sum()
    if total < _EPS:
        return 0.0, mu_a
    return float((mu_a @ vertices).sum() / total), mu_a


def infer_rows(
    mu_dr: np.ndarray,
    safety: np.ndarray,
    relation: np.ndarray,
    vertices: np.ndarray,
    aggregate: str = "sum_dr_terms",
) -> np.ndarray:
    """:func:`infer`'s crisp output for each row of ``mu_dr`` ``(P, L)`` at once: ``(P,)``, the
    same operations row by row (a table is built in one call instead of P)."""
    fire = np.minimum(np.minimum(mu_dr[:, :, None, None], safety[None, None, :, None]), relation[None])
    mu_a = fire.max(axis=2)  # (P, L, N)
    if aggregate == "max":
        mu_a = mu_a.max(axis=1, keepdims=True)
    total = mu_a.sum(axis=(1, 2))
    fired = total >= _EPS
    return np.where(fired, (mu_a @ vertices).sum(axis=1) / np.where(fired, total, 1.0), 0.0)
