"""Deprojection: pixel + depth -> camera point is the inverse of projection, with distortion."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.perception.deproject import camera_to_map, deproject, project

K = np.array([[615.0, 0.0, 322.0], [0.0, 610.0, 241.0], [0.0, 0.0, 1.0]])
D435_LIKE = np.array([0.05, -0.08, 0.001, -0.0005, 0.02])

coords = st.floats(-0.6, 0.6)


@given(st.lists(st.tuples(coords, coords, st.floats(0.3, 6.0)), min_size=1, max_size=20), st.booleans())
def test_deproject_inverts_project(points, distorted):
    p = np.array(points) * np.array([[1.0, 0.75, 1.0]])
    p[:, :2] *= p[:, 2:3]  # keep points inside the field of view
    dist = D435_LIKE if distorted else None
    pixels = project(p, K, dist)
    back = deproject(pixels, p[:, 2], K, dist)
    np.testing.assert_allclose(back, p, atol=1e-6)


def test_pinhole_formula_reads_fx_and_cx_from_the_right_entries():
    # x = (u - cx) z / fx and y = (v - cy) z / fy (the paper's pseudo-code swaps the unpacking)
    point = deproject(np.array([[422.0, 141.0]]), np.array([2.0]), K)[0]
    np.testing.assert_allclose(point, [100.0 * 2.0 / 615.0, -100.0 * 2.0 / 610.0, 2.0])


def test_camera_to_map_applies_the_pose():
    T = np.eye(4)
    T[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # optical frame looking along map +x
    T[:3, 3] = [1.0, 2.0, 0.5]
    # 2 m ahead, 0.1 m right, 0.2 m down in the optical frame
    np.testing.assert_allclose(camera_to_map(np.array([[0.1, 0.2, 2.0]]), T), [[3.0, 1.9, 0.3]])
