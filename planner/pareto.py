"""Pareto dominance, non-dominated filtering, hypervolume, and judging single paths against a front.

All objectives are minimised. Costs are floating-point sums of per-move costs, so two paths whose
costs are mathematically equal can differ in the last bits (sums taken in another order). Every
comparison here therefore takes an absolute per-objective tolerance ``tol`` (a vector, one entry
per objective; ``None`` or zeros means exact comparison):

* ``a`` *weakly dominates* ``b`` when ``a[k] <= b[k] + tol[k]`` for every ``k``;
* ``a`` and ``b`` are *equal* when ``|a[k] - b[k]| <= tol[k]`` for every ``k``;
* ``a`` *dominates* ``b`` when it weakly dominates it and they are not equal.

:func:`planner.mosearch.tolerances` gives the tolerance the Pareto search uses (1e-9 relative to
the largest cost a path can plausibly reach); use the same vector when comparing its fronts.

Hypervolumes are computed by ``moocore`` against a reference point; :func:`reference_point` is the
default one (the front's nadir pushed out by 10 % of the front's range in each objective).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import moocore
import numpy as np
from numba import njit

from planner.objectives import path_objectives

if TYPE_CHECKING:
    from planner.problem import PlanResult, SearchProblem

#: Fraction of the front's range by which the default reference point lies beyond the nadir.
REFERENCE_MARGIN = 0.1


def _tol(tol: Sequence[float] | np.ndarray | None, d: int) -> np.ndarray:
    if tol is None:
        return np.zeros(d)
    out = np.broadcast_to(np.asarray(tol, dtype=float), (d,))
    if (out < 0).any() or not np.isfinite(out).all():
        raise ValueError(f"tolerance must be finite and non-negative, got {tol!r}")
    return out


def weakly_dominates(a: np.ndarray, b: np.ndarray, tol: np.ndarray | None = None) -> bool:
    """Whether cost vector ``a`` is no worse than ``b`` in every objective (within ``tol``)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(np.all(a <= b + _tol(tol, a.size)))


def equal(a: np.ndarray, b: np.ndarray, tol: np.ndarray | None = None) -> bool:
    """Whether ``a`` and ``b`` are the same cost vector within ``tol``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= _tol(tol, a.size)))


@njit(cache=True)
def dominates_kernel(a: np.ndarray, b: np.ndarray, tol: np.ndarray) -> bool:
    """Compiled :func:`dominates` (``tol`` an array of the vectors' length; zeros for exact)."""
    strict = False
    for i in range(a.shape[0]):
        if a[i] > b[i] + tol[i]:
            return False
        if a[i] < b[i] - tol[i]:
            strict = True
    return strict


def dominates(a: np.ndarray, b: np.ndarray, tol: np.ndarray | None = None) -> bool:
    """Whether ``a`` dominates ``b``: weakly better everywhere and not equal (within ``tol``).

    The one definition of dominance in the project; the searches call :func:`dominates_kernel`.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(dominates_kernel(a, b, np.ascontiguousarray(_tol(tol, a.size), dtype=float)))


def nondominated_mask(points: np.ndarray, tol: np.ndarray | None = None) -> np.ndarray:
    """Mask of the points that no other point dominates, keeping one point per group of equal ones.

    Of a group of equal points (within ``tol``) the lexicographically smallest is kept (the first
    in input order among exact ties). With no tolerance this is ``moocore.is_nondominated``.

    Parameters
    ----------
    points
        ``(n, d)`` cost vectors.
    tol
        Per-objective absolute tolerance (see the module docstring).

    Returns
    -------
    numpy.ndarray
        Boolean mask of length ``n``.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2:
        raise ValueError(f"points must be an (n, d) array, got shape {pts.shape}")
    n, d = pts.shape
    t = _tol(tol, d)
    if n == 0:
        return np.zeros(0, dtype=bool)
    if not t.any():
        return np.asarray(moocore.is_nondominated(pts, keep_weakly=False), dtype=bool)
    order = np.lexsort(pts.T[::-1])
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n)
    keep = np.ones(n, dtype=bool)
    chunk = max(1, 2_000_000 // max(n * d, 1))
    for lo in range(0, n, chunk):
        p = pts[lo : lo + chunk]  # (c, d)
        weak = np.all(pts[None, :, :] <= p[:, None, :] + t, axis=2)  # weak[i, j]: j weakly dom. p_i
        same = np.all(np.abs(pts[None, :, :] - p[:, None, :]) <= t, axis=2)
        earlier = rank[None, :] < rank[lo : lo + chunk, None]
        beaten = (weak & ~same) | (same & earlier)
        keep[lo : lo + chunk] = ~beaten.any(axis=1)
    return keep


def nondominated(points: np.ndarray, tol: np.ndarray | None = None) -> np.ndarray:
    """Indices of :func:`nondominated_mask`, sorted lexicographically by the cost vectors."""
    pts = np.asarray(points, dtype=float)
    idx = np.flatnonzero(nondominated_mask(pts, tol))
    if idx.size == 0:
        return idx
    return idx[np.lexsort(pts[idx].T[::-1])]


def reference_point(front: np.ndarray, margin: float = REFERENCE_MARGIN) -> np.ndarray:
    """Default hypervolume reference point: nadir + ``margin`` x (nadir - ideal) per objective.

    Where the front has no spread in an objective, ``margin`` x max(|nadir|, 1) is used instead.
    """
    pts = np.asarray(front, dtype=float)
    if pts.ndim != 2 or len(pts) == 0:
        raise ValueError("reference point of an empty front")
    nadir = pts.max(axis=0)
    span = nadir - pts.min(axis=0)
    span = np.where(span > 0, span, np.maximum(np.abs(nadir), 1.0))
    return nadir + margin * span


def hypervolume(points: np.ndarray, ref: np.ndarray) -> float:
    """Hypervolume (area in 2-D) dominated by ``points`` and bounded by ``ref`` (``moocore``).

    Points that do not strictly dominate ``ref`` contribute nothing.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, np.size(ref))
    ref = np.asarray(ref, dtype=float)
    pts = pts[np.all(pts < ref, axis=1)]
    if len(pts) == 0:
        return 0.0
    return float(moocore.hypervolume(pts, ref=ref))


@dataclass(frozen=True)
class Judgement:
    """Where one path's cost vector stands against a Pareto front.

    Attributes
    ----------
    point
        The path's cost vector.
    on_front
        The vector equals a front vector (within the tolerance); ``front_index`` says which.
    dominated_by
        Indices of the front paths that dominate it (empty when it is on the front).
    best_dominator
        The dominating front path whose smallest range-normalised margin is largest (the one that
        beats the path by most in every objective; ties go to the larger sum, then the lower
        index), or ``None``.
    margins
        ``point - front[best_dominator]`` per objective (how much worse the path is; 0 where they are
        equal within the tolerance), or ``None``.
    relative_margins
        ``margins / front[best_dominator]`` per objective (``nan`` where that is 0), or ``None``.
    hypervolume_share
        Hypervolume of the point alone over the front's hypervolume, same reference point.
    """

    point: tuple[float, ...]
    on_front: bool
    front_index: int | None
    dominated_by: tuple[int, ...]
    best_dominator: int | None
    margins: tuple[float, ...] | None
    relative_margins: tuple[float, ...] | None
    hypervolume_share: float

    def to_dict(self, names: Sequence[str]) -> dict[str, object]:
        """JSON-ready dict with per-objective values keyed by ``names``."""

        def named(v: tuple[float, ...] | None) -> dict[str, float | None] | None:
            if v is None:
                return None
            return {n: (None if not np.isfinite(x) else float(x)) for n, x in zip(names, v, strict=True)}

        return {
            "objectives": named(self.point),
            "on_front": self.on_front,
            "front_index": self.front_index,
            "dominated_by": list(self.dominated_by),
            "best_dominator": self.best_dominator,
            "margins": named(self.margins),
            "relative_margins": named(self.relative_margins),
            "hypervolume_share": self.hypervolume_share,
        }


def judge(
    point: np.ndarray,
    front: np.ndarray,
    ref: np.ndarray | None = None,
    tol: np.ndarray | None = None,
) -> Judgement:
    """Judge one cost vector against a front.

    Parameters
    ----------
    point
        ``(d,)`` cost vector of a single path.
    front
        ``(m, d)`` cost vectors of the front paths, in the front's order (indices refer to it).
    ref
        Hypervolume reference point (default :func:`reference_point` of the front).
    tol
        Per-objective tolerance (see the module docstring).

    Returns
    -------
    Judgement
    """
    p = np.asarray(point, dtype=float)
    f = np.asarray(front, dtype=float).reshape(-1, p.size)
    t = _tol(tol, p.size)
    if len(f) == 0:
        return Judgement(tuple(map(float, p)), False, None, (), None, None, None, 0.0)
    ref = reference_point(f) if ref is None else np.asarray(ref, dtype=float)
    same = np.all(np.abs(f - p) <= t, axis=1)
    weak = np.all(f <= p + t, axis=1)
    dom = np.flatnonzero(weak & ~same)
    front_index = int(np.flatnonzero(same)[0]) if same.any() else None
    best = margins = rel = None
    if dom.size:
        span = f.max(axis=0) - f.min(axis=0)
        span = np.where(span > 0, span, 1.0)
        norm = (p - f[dom]) / span
        # largest smallest normalised margin (beats it in every objective by most), then largest sum
        order = np.lexsort((-norm.sum(axis=1), -norm.min(axis=1)))
        best = int(dom[order[0]])
        m = p - f[best]
        m = np.where(np.abs(m) <= t, 0.0, m)  # equal within the tolerance: no margin
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(f[best] != 0, m / np.where(f[best] != 0, f[best], 1.0), np.nan)
        margins = tuple(float(x) for x in m)
        rel = tuple(float(x) for x in r)
    hv_front = hypervolume(f, ref)
    share = hypervolume(p[None, :], ref) / hv_front if hv_front > 0 else 0.0
    return Judgement(
        point=tuple(float(x) for x in p),
        on_front=front_index is not None,
        front_index=front_index,
        dominated_by=tuple(int(i) for i in dom),
        best_dominator=best,
        margins=margins,
        relative_margins=rel,
        hypervolume_share=float(share),
    )


def judge_results(problem: SearchProblem, results: Sequence[PlanResult]) -> dict[str, Judgement]:
    """Judge every single-path result against the first ``pareto`` result of the same run.

    The single paths' cost vectors are summed from the same move tables and objectives as the
    front; the reference point and tolerance are the front's own.

    Returns
    -------
    dict
        Algorithm name -> :class:`Judgement`, for each result that found a path and is not a
        Pareto result; empty when there is no Pareto result (or it found no path).
    """
    fronts = [r for r in results if "front_objectives" in r.extra]
    if not fronts or not fronts[0].found:
        return {}
    ref_result = fronts[0]
    names = tuple(ref_result.extra["objectives"])
    front = np.array(ref_result.extra["front_objectives"], dtype=float)
    ref = np.array(ref_result.extra["reference_point"], dtype=float)
    tol = np.array(ref_result.extra["tolerance"], dtype=float)
    out: dict[str, Judgement] = {}
    for r in results:
        if "front_objectives" in r.extra or not r.found:
            continue
        vec = path_objectives(np.array(r.paths[0].cells), problem.tables, names, problem.width)
        out[r.algorithm] = judge(vec, front, ref, tol)
    return out
