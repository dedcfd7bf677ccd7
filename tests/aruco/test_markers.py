"""Dictionaries by name, a marker's corners, the default room layout."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.markers import (
    MarkerLayout,
    dictionary,
    dictionary_size,
    facing,
    marker_corners,
    placed,
    room_layout,
)
from coloc_fg.errors import ConfigError


def test_unknown_dictionaries_list_the_known_ones():
    with pytest.raises(ConfigError, match="known: .*DICT_4X4_50.*DICT_6X6_250"):
        dictionary("DICT_9X9_1")
    assert dictionary_size("DICT_4X4_50") == 50


def test_corners_in_the_detectors_order():
    c = marker_corners(0.2)
    np.testing.assert_allclose(c, [[-0.1, 0.1, 0], [0.1, 0.1, 0], [0.1, -0.1, 0],
                                   [-0.1, -0.1, 0]])


def test_facing_gives_an_upright_marker_looking_along_the_normal():
    pose = facing(np.array([3.5, 0.0, 1.2]), np.array([-1.0, 0.0, 0.0]))
    assert geo.is_rotation(pose[:3, :3])
    np.testing.assert_allclose(pose[:3, 2], [-1, 0, 0], atol=1e-12)  # z: out of the paper
    np.testing.assert_allclose(pose[:3, 1], [0, 0, 1], atol=1e-12)  # y: up


def test_the_default_room():
    layout = room_layout()
    assert len(layout) == 56 and sum(layout.anchor) == 4
    pos = layout.world_T_marker[:, :3, 3]
    assert np.all(np.abs(pos[:, :2]).max(axis=1) == pytest.approx(3.499))  # on the walls
    assert set(np.round(pos[:, 2], 3)) == {1.2, 2.0}
    # every marker faces the room's centre
    to_centre = -pos[:, :2] / np.linalg.norm(pos[:, :2], axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", layout.world_T_marker[:, :2, 2], to_centre) > 0.5)
    corners = layout.world_corners()
    np.testing.assert_allclose(np.linalg.norm(corners[:, 0] - corners[:, 1], axis=1), 0.2)


def test_hand_placed_markers_move_in_their_walls_plane_and_the_anchors_stay():
    room = room_layout()
    anchor = np.asarray(room.anchor)
    moved = placed(room, 0.05, 5.0, np.random.default_rng(0))
    miss = geo.inverse(room.world_T_marker) @ moved.world_T_marker
    np.testing.assert_array_equal(moved.world_T_marker[anchor], room.world_T_marker[anchor])
    shift = np.linalg.norm(miss[~anchor, :2, 3], axis=1)
    assert 0.03 < np.sqrt(np.mean(shift ** 2)) / np.sqrt(2) < 0.07  # sigma 5 cm per axis
    np.testing.assert_allclose(miss[:, 2, 3], 0.0, atol=1e-12)  # in the plane
    np.testing.assert_allclose(miss[:, 2, 2], 1.0)  # turned about the normal only
    turn = np.degrees(np.arctan2(miss[~anchor, 1, 0], miss[~anchor, 0, 0]))
    assert 3.0 < np.std(turn) < 7.0
    assert placed(room, 0.0, 0.0, np.random.default_rng(0)) is room
    off = placed(room, 0.0, 0.0, np.random.default_rng(0), wall_m=0.002)
    depth = (geo.inverse(room.world_T_marker) @ off.world_T_marker)[~anchor, 2, 3]
    assert 0.001 < np.std(depth) < 0.003


@pytest.mark.parametrize("kwargs, message", [
    ({"ids": (1, 1), "world_T_marker": np.stack([np.eye(4)] * 2), "anchor": (True, False)},
     "distinct ids"),
    ({"ids": (60,), "world_T_marker": np.eye(4)[None], "anchor": (True,)}, "ids 0-49"),
    ({"ids": (1,), "world_T_marker": np.eye(4)[None], "anchor": ()}, "one each per marker"),
    ({"ids": (1,), "world_T_marker": np.eye(4)[None], "anchor": (True,), "size_m": 0.0},
     "size_m"),
])
def test_bad_layouts(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        MarkerLayout(dictionary="DICT_4X4_50", **kwargs)
