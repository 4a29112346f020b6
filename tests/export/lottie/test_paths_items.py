"""paths: the topology's documented weights and references, where closing merges, and the keyframed Lottie
path property and item."""

from __future__ import annotations

import numpy as np
import pytest

from flexiclip.export.lottie.paths import MERGE_TOLERANCE, bezier_topology, path_item, path_property


def test_weights_are_0_for_lines_1_for_cubics_and_2_3_for_quadratics() -> None:
    pts = np.array([[0, 0], [10, 0], [15, 5], [20, 10], [25, 0], [30, 10], [40, 0]], dtype=np.float64)
    (sub,) = bezier_topology("MLQC", pts)
    assert sub.vertex.tolist() == [0, 1, 3, 6] and not sub.closed
    assert sub.vertex.dtype == sub.in_ref.dtype == sub.out_ref.dtype == np.int64
    np.testing.assert_array_equal(sub.out_weight, [0.0, 2.0 / 3.0, 1.0, 0.0])
    np.testing.assert_array_equal(sub.in_weight, [0.0, 0.0, 2.0 / 3.0, 1.0])
    assert sub.out_ref.tolist()[1:3] == [2, 4] and sub.in_ref.tolist()[2:] == [2, 5]


def test_closing_merges_a_last_vertex_on_the_first_and_keeps_its_in_tangent() -> None:
    # L to (10, 0), then a quadratic back onto the start: the first vertex takes the quadratic's in tangent
    pts = np.array([[0, 0], [10, 0], [5, 8], [0, 0]], dtype=np.float64)
    (sub,) = bezier_topology("MLQZ", pts)
    assert sub.closed and sub.vertex.tolist() == [0, 1]
    assert sub.in_ref[0] == 2 and sub.in_weight[0] == 2.0 / 3.0
    assert sub.out_weight.tolist() == [0.0, 2.0 / 3.0]
    # exactly MERGE_TOLERANCE apart is the same vertex; twice that is not
    for gap, merged in ((MERGE_TOLERANCE, True), (2 * MERGE_TOLERANCE, False)):
        end = pts.copy()
        end[3] = [gap, 0.0]
        (sub,) = bezier_topology("MLQZ", end)
        assert len(sub.vertex) == (2 if merged else 3), gap
    # an open path that comes back to its start keeps both ends
    (open_sub,) = bezier_topology("MLQ", pts)
    assert open_sub.vertex.tolist() == [0, 1, 3] and not open_sub.closed
    # a closed line back onto its start is one point: nothing drawn
    assert bezier_topology("MLZ", np.array([[3.0, 4.0], [3.0, 4.0]])) == []


def test_path_property_keyframes_rounded_vertices_and_tangents_static_when_still() -> None:
    pts = np.array([[0.123456, 0.0], [10.0, 0.0], [15.0, 5.0], [20.0, 10.0]])
    (sub,) = bezier_topology("MLQ", pts)
    still = path_property(sub, np.stack([pts, pts]), 2)
    assert still == {"a": 0, "k": {"c": False, "v": [[0.12, 0.0], [10.0, 0.0], [20.0, 10.0]],
                                   "i": [[0.0, 0.0], [0.0, 0.0], [-3.33, -3.33]],
                                   "o": [[0.0, 0.0], [3.33, 3.33], [0.0, 0.0]]}}
    moved = pts + [1.0, 2.0]
    prop = path_property(sub, np.stack([pts, moved]), 3, closed=True)
    assert prop["a"] == 1 and [k["t"] for k in prop["k"]] == [0, 1, 2]
    assert [k["s"][0]["v"][0] for k in prop["k"]] == [[0.123, 0.0], [1.123, 2.0], [0.123, 0.0]]
    assert all(k["s"][0]["c"] is True for k in prop["k"])  # the override closes it
    item = path_item(sub, np.stack([pts, pts]), 2, "outline 3")
    assert item == {"ty": "sh", "nm": "outline 3", "ks": still}


def test_errors_name_the_bad_commands_and_counts() -> None:
    with pytest.raises(ValueError) as err:
        bezier_topology("MAL", np.zeros((3, 2)))
    assert str(err.value) == "unsupported path commands ['A']"
    with pytest.raises(ValueError) as err:
        bezier_topology("ML", np.zeros((3, 2)))
    assert str(err.value) == "commands need 2 points, got shape (3, 2)"
    with pytest.raises(ValueError) as err:
        bezier_topology("MLZL", np.zeros((3, 2)))
    assert str(err.value) == "path command 'L' before any M"
