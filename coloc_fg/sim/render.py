"""Camera images of printed markers, for OpenCV's real detector to find (the rendered mode).

Each visible marker's bitmap (``cv2.aruco.generateImageMarker``, with one cell of white paper
around it) is warped into the frame by the homography of its projected outer corners, over a
background, under the frame's lighting (a gain on paper and ink), blurred along the marker's
image motion during the exposure, with pixel noise. Markers are small in the image, so the
projection through the lens's distortion is taken as a homography per marker (exact without
distortion). Pixel centres are at integer coordinates, as in OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.markers import MarkerLayout, dictionary

FloatArray = geo.FloatArray

_LEVELS = (2, 4, 8, 16, 32)  #: texture resolutions [px per marker cell]
INK, PAPER = 25.0, 235.0  #: grey levels of the print under full light


@dataclass(frozen=True)
class Lighting:
    background: float = 110.0  #: grey level of the walls
    gain_range: tuple[float, float] = (0.6, 1.0)  #: per frame, uniform
    pixel_noise: float = 3.0  #: sigma of the pixel noise [grey levels]


class MarkerRenderer:
    """Renders a layout's markers as one camera sees them."""

    def __init__(self, camera: Camera, layout: MarkerLayout, lighting: Lighting | None = None):
        import cv2

        if camera.width is None:
            raise ValueError("rendering needs the camera's image size")
        self.camera, self.layout = camera, layout
        self.lighting = lighting or Lighting()
        d = dictionary(layout.dictionary)
        self.cells = d.markerSize + 2  # code and black border
        self.textures: list[list[np.ndarray]] = []
        for marker_id in layout.ids:
            levels = []
            for cp in _LEVELS:
                bitmap = cv2.aruco.generateImageMarker(d, marker_id, self.cells * cp,
                                                       borderBits=1)
                levels.append(cv2.copyMakeBorder(bitmap, cp, cp, cp, cp, cv2.BORDER_CONSTANT,
                                                 value=255))
            self.textures.append(levels)
        h = layout.size_m / 2 + layout.size_m / self.cells  # the paper's edge
        self._outer = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        self._world_outer = geo.transform_points(layout.world_T_marker[:, None],
                                                 self._outer[None])

    def render(self, camera_T_world: FloatArray, motion_px: FloatArray | None,
               rng: np.random.Generator) -> np.ndarray:
        """One grey frame (height, width) uint8. ``motion_px`` (M, 2): each marker's image
        motion during the exposure (None: no blur)."""
        import cv2

        cam = self.camera
        light = self.lighting
        gain = rng.uniform(*light.gain_range)
        background = np.float32(light.background * gain)
        pts = geo.transform_points(camera_T_world, self._world_outer)  # (M, 4, 3)
        front = np.all(pts[..., 2] > 0.05, axis=1)
        # the marker faces the camera: its normal points toward the camera centre
        normals = camera_T_world[:3, :3] @ self.layout.world_T_marker[:, :3, 2].T
        centres = pts.mean(axis=1)
        facing = np.einsum("ij,ji->i", centres, normals) < 0
        drawn = []  # each marker seen: its corners [px], blur and box (y0, y1, x0, x1)
        for m in np.flatnonzero(front & facing):
            px = cam.project(pts[m])
            x0, y0 = np.floor(px.min(axis=0)).astype(int) - 2
            x1, y1 = np.ceil(px.max(axis=0)).astype(int) + 2
            blur = np.zeros(2) if motion_px is None else motion_px[m]
            pad = int(np.ceil(np.abs(blur).max())) + 1
            x0, y0 = max(x0 - pad, 0), max(y0 - pad, 0)
            x1, y1 = min(x1 + pad, cam.width), min(y1 + pad, cam.height)
            if x1 - x0 >= 4 and y1 - y0 >= 4:
                drawn.append((m, px, blur, (y0, y1, x0, x1)))
        # only the boxes are drawn on: the frame is the background's grey elsewhere, made
        # to bytes once (not pixel by pixel over the whole frame, most of it never drawn on)
        image = np.empty((cam.height, cam.width), np.float32)
        for *_, (y0, y1, x0, x1) in drawn:
            image[y0:y1, x0:x1] = background
        for m, px, blur, (y0, y1, x0, x1) in drawn:
            side = float(np.linalg.norm(px[1] - px[0]) + np.linalg.norm(px[3] - px[0])) / 2
            level = next((k for k, cp in enumerate(_LEVELS) if cp * (self.cells + 2) >= side),
                         len(_LEVELS) - 1)
            tex = self.textures[m][level]
            t = tex.shape[0] - 0.5
            src = np.array([[-0.5, -0.5], [t, -0.5], [t, t], [-0.5, t]], np.float32)
            H = cv2.getPerspectiveTransform(src, (px - (x0, y0)).astype(np.float32))
            roi = image[y0:y1, x0:x1]
            shaded = (INK + (PAPER - INK) * (tex.astype(np.float32) / 255.0)) * gain
            cv2.warpPerspective(shaded, H, (x1 - x0, y1 - y0), dst=roi,
                                flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)
            if np.hypot(*blur) > 0.5:
                roi[:] = cv2.filter2D(roi, -1, _line_kernel(blur),
                                      borderType=cv2.BORDER_REPLICATE)
        for *_, (y0, y1, x0, x1) in drawn:  # noise where it matters: on and around them
            roi = image[y0:y1, x0:x1]
            roi += rng.normal(0.0, light.pixel_noise, roi.shape).astype(np.float32)
        frame = np.full(image.shape, np.clip(background, 0, 255).astype(np.uint8), np.uint8)
        for *_, (y0, y1, x0, x1) in drawn:
            frame[y0:y1, x0:x1] = np.clip(image[y0:y1, x0:x1], 0, 255).astype(np.uint8)
        return frame


def _line_kernel(motion: FloatArray) -> np.ndarray:
    """A normalised kernel that smears along ``motion`` [px] (a box along a line)."""
    n = int(np.ceil(np.abs(motion).max())) * 2 + 1
    k = np.zeros((n, n), np.float32)
    c = n // 2
    steps = max(int(np.ceil(np.hypot(*motion))) * 4, 2)
    for a in np.linspace(-0.5, 0.5, steps):
        x, y = c + a * motion[0], c + a * motion[1]
        ix, iy = int(np.floor(x)), int(np.floor(y))
        fx, fy = x - ix, y - iy
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)),
                          (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            if 0 <= ix + dx < n and 0 <= iy + dy < n:
                k[iy + dy, ix + dx] += w
    return k / k.sum()

