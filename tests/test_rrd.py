"""Recordings written in bulk are read back with rerun's own tool: valid, with every entity
and row where it was written."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.errors import ColocError
from coloc_fg.rrd import RecordingWriter, Views, entity_rows, verify


def _poses(n: int) -> np.ndarray:
    t = np.arange(n) / 100.0
    return geo.make_pose(geo.rot_z(t), np.c_[np.cos(t), np.sin(t), np.full(n, 1.7)])


def test_what_is_written_is_read_back(tmp_path):
    n = 1234
    stamps = np.arange(n) / 100.0
    w = RecordingWriter("test")
    w.floor("world/room", 3.5, 1.0)
    w.poses("world/user1/truth/eye", stamps, _poses(n))
    w.path("world/user1/truth/path", _poses(n)[:, :3, 3])
    w.scalars("errors/user1/threshold/ate", stamps[10:], np.linspace(0, 0.1, n - 10))
    w.events("events/user1/threshold", [1.0, 2.5, 3.0], ["START -> TRACK: a", "b", "c"],
             ["INFO", "WARN", "ERROR"])
    w.poses("world/user1/empty", np.zeros(0), np.zeros((0, 4, 4)))  # nothing: no entity
    path = tmp_path / "a.rrd"
    path.write_bytes(w.finish(Views("world", "room", [("error [m]", ["errors/**"])],
                                    log_origin="events")))
    verify(path)
    rows = entity_rows(path)
    assert rows["world/user1/truth/eye"] == {"Transform3D": n, "TransformAxes3D": 1}
    assert rows["errors/user1/threshold/ate"] == {"Scalars": n - 10}
    assert rows["events/user1/threshold"] == {"TextLog": 3}
    assert rows["world/room"] == {"LineStrips3D": 1}
    assert rows["world/user1/truth/path"] == {"LineStrips3D": 1}
    assert "world/user1/empty" not in rows


def test_a_truncated_recording_is_refused(tmp_path):
    w = RecordingWriter("test")
    w.poses("world/a", np.arange(500) / 100.0, _poses(500))
    data = w.finish()
    path = tmp_path / "cut.rrd"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ColocError, match="cut.rrd: not a valid rerun recording"):
        verify(path)
