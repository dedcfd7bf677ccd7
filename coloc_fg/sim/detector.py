"""What a simulated camera's marker detector finds, image after image, in either mode: the
rendered mode's images through OpenCV's ``ArucoDetector``, or the fast mode's model of it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import Detections, detect_markers, make_detector
from ..aruco.markers import MarkerLayout
from .detection_model import DetectionModel, FastDetector
from .render import Lighting, MarkerRenderer

FloatArray = geo.FloatArray

Mode = Literal["fast", "rendered"]
MODES: tuple[str, ...] = get_args(Mode)


class SimDetector:
    """One camera model's detector on a layout, in mode ``fast`` or ``rendered``."""

    def __init__(self, mode: Mode, camera: Camera, layout: MarkerLayout,
                 detection: DetectionModel, pixel_noise: float):
        if mode not in MODES:
            raise ValueError(f"detector mode {mode!r}: expected one of {', '.join(MODES)}")
        self.mode = mode
        if mode == "rendered":
            self.renderer = MarkerRenderer(camera, layout, Lighting(pixel_noise=pixel_noise))
            self.detector = make_detector(layout.dictionary)
        else:
            self.fast = FastDetector(camera, layout, detection)

    def detect_frames(self, camera_T_layout: FloatArray, motion_px: FloatArray,
                      rng: np.random.Generator,
                      frame_rngs: Sequence[np.random.Generator] | None) -> list[Detections]:
        """The markers found in each image: the camera at ``camera_T_layout`` (N, 4, 4), each
        marker's centre moving ``motion_px`` (N, M, 2) in the image during the exposure.
        Rendered: image ``i`` drawn on ``frame_rngs[i]``; fast: all on ``rng``, image after
        image."""
        if self.mode == "fast":
            return self.fast.detect_frames(camera_T_layout, motion_px, rng)
        if frame_rngs is None or len(frame_rngs) != len(camera_T_layout):
            raise ValueError("the rendered mode draws each image on its own generator: "
                             f"expected {len(camera_T_layout)} of them")
        return [detect_markers(self.renderer.render(pose, moved, frame_rng), self.detector)
                for pose, moved, frame_rng in zip(camera_T_layout, motion_px, frame_rngs,
                                                  strict=True)]
