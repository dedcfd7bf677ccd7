"""A reference kind: a tracker that logs each sample with a quality score, in a CSV with the
header ``capture_s,arrival_s,x,y,z,qx,qy,qz,qw,score`` (metres, right-handed Z up); a sample
scored below ``min_score`` carries no measurement."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from coloc_fg.errors import FormatError
from coloc_fg.geometry import from_pos_quat_xyzw
from coloc_fg.reference import ReferenceStream

HEADER = "capture_s,arrival_s,x,y,z,qx,qy,qz,qw,score"


@dataclass(frozen=True)
class ScoredStream(ReferenceStream):
    body: str
    capture_stamps: np.ndarray
    arrival_stamps: np.ndarray
    world_T_body: np.ndarray
    score: np.ndarray
    min_score: float

    kind: ClassVar[str] = "scored_csv"

    @property
    def measured(self) -> np.ndarray:
        return self.score >= self.min_score


def read_scored_csv(path, min_score: float = 0.5, body: str = "tracker") -> ScoredStream:
    with open(path, encoding="utf-8") as f:
        if f.readline().strip() != HEADER:
            raise FormatError(path, f"expected the header {HEADER}", line=1)
        try:
            data = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise FormatError(path, f"expected 10 numbers per row ({exc})") from None
    if data.shape[1] != 10:
        raise FormatError(path, f"expected 10 columns, got {data.shape[1]}")
    return ScoredStream(body, data[:, 0], data[:, 1], from_pos_quat_xyzw(data[:, 2:5],
                                                                          data[:, 5:9]),
                        data[:, 9], min_score)
