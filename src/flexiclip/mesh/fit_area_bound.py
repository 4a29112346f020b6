"""The triangle-area bound that meshes a silhouette with about a given number of faces."""

from __future__ import annotations

from collections.abc import Callable

#: Faces over the budget that are let pass (10 %): a silhouette meshed within it is kept.
BUDGET_SLACK = 0.10


def fit_area_bound(count_faces: Callable[[float], int], bound: float, budget: float,
                   slack: float = BUDGET_SLACK) -> float:
    """Raise an area bound whose mesh would have more than ``(1 + slack) · budget`` faces.

    The bound is estimated from the silhouette's area (``MeshConfig.area_bound``), but
    Triangle's count also grows with the outline (its minimum angle adds small faces
    along every thin part and notch): measured faces per (area / bound) ranged from 1.56 to
    2.04 over emoji and drawings, so a budget of 800 gave up to 1103 faces. One trial
    triangulation counts the faces ``n`` at ``bound``; over the slack, the bound grows by
    ``n / budget`` (the interior's count falls as ``1 / bound``, the outline's more slowly:
    the result lands at or a little under the budget).

    Parameters
    ----------
    count_faces : callable
        ``count_faces(bound)``: the number of faces the mesh would have at area bound ``bound``.
    bound : float
        The estimated area bound (px²), > 0.
    budget : float
        The faces wanted, > 0.
    slack : float
        Fraction over ``budget`` that is accepted as it is.

    Returns
    -------
    float
        ``bound``, or ``bound · n / budget`` when ``n > (1 + slack) · budget``.
    """
    if not (bound > 0 and budget > 0):
        raise ValueError(f"bound and budget must be positive, got {bound} and {budget}")
    n = count_faces(bound)
    return bound * n / budget if n > (1.0 + slack) * budget else bound

