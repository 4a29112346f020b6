"""The area bound that holds a mesh to its face budget."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.mesh.fit_area_bound import BUDGET_SLACK, fit_area_bound


def test_a_count_over_the_slack_raises_the_bound_by_its_ratio() -> None:
    calls: list[float] = []

    def count(bound: float) -> int:  # faces ∝ 1 / bound, as an interior's
        calls.append(bound)
        return round(9000.0 / bound)

    assert fit_area_bound(count, 10.0, 600.0) == pytest.approx(10.0 * 900 / 600)  # 900 faces: 1.5x
    assert fit_area_bound(count, 14.0, 600.0) == 14.0  # 643 faces: within the slack
    assert fit_area_bound(count, 10.0, 818.0, slack=0.0) == pytest.approx(10.0 * 900 / 818)
    assert calls == [10.0, 14.0, 10.0]  # one trial count each
    assert round(9000.0 / fit_area_bound(count, 10.0, 600.0)) == 600  # lands on the budget
    with pytest.raises(ValueError, match="positive"):
        fit_area_bound(count, 0.0, 600.0)
    assert 0 < BUDGET_SLACK < 0.5


def test_a_spiky_silhouette_is_held_to_its_face_budget(monkeypatch) -> None:
    import flexiclip.mesh.build_mesh as build
    from tests.mesh.test_build_mesh import _clipart, _coverage

    def star(x: np.ndarray, y: np.ndarray) -> np.ndarray:  # a disc with 24 thin spikes, 128 px canvas
        r, t = np.hypot(x - 64, y - 64), np.arctan2(y - 64, x - 64)
        return 30 + 22 * np.maximum(0.0, np.cos(12 * t)) ** 12 - r

    spiky = _clipart([_coverage(star)], [], [(64, 64), (50, 70), (80, 60)])
    budget = 300
    fitted = build.build_mesh(spiky, build.MeshConfig(face_budget=budget)).num_faces
    monkeypatch.setattr(build, "fit_area_bound", lambda count, bound, wanted: bound)  # the estimate alone
    unfitted = build.build_mesh(spiky, build.MeshConfig(face_budget=budget)).num_faces
    assert unfitted > (1 + BUDGET_SLACK) * budget  # the outline's small faces overshoot the estimate
    assert 0.7 * budget < fitted <= (1 + BUDGET_SLACK) * budget
