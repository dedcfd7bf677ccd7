"""Calibration files: what ``coloc-fg calibrate`` writes and ``coloc-fg eval --calibration``
reads (YAML: ``body_T_eye`` and ``world_T_track`` as 4x4 row lists and as position +
``quat_xyzw``, ``clock_offset_s``, the method, pairs and residual)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from .. import geometry as geo
from ..errors import ConfigError
from .result import CalibrationResult

FloatArray = geo.FloatArray


def save_calibration(path, result: CalibrationResult, extra: dict | None = None) -> None:
    """Write a calibration as YAML: ``body_T_eye`` and ``world_T_track`` as 4x4 row lists
    (and as position + ``quat_xyzw``), the clock offset [s], the method and its residual."""
    def pose(m: FloatArray) -> dict:
        pos, quat = geo.to_pos_quat_xyzw(m)
        return {"matrix": np.asarray(m).tolist(), "position_m": pos.tolist(),
                "quat_xyzw": quat.tolist()}

    data = {"method": str(result.method), "body_T_eye": pose(result.body_T_eye),
            "world_T_track": pose(result.world_T_track),
            "clock_offset_s": float(result.clock_offset_s), "pairs": int(result.pairs),
            "residual_rmse_m": float(result.residual_rmse_m), **(extra or {})}
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_calibration(path) -> CalibrationResult:
    """Read what :func:`save_calibration` wrote; errors name the file and the key."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{p}: not a readable calibration ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping (a file written by coloc-fg calibrate)")

    def matrix(key: str) -> FloatArray:
        try:
            m = np.array(data[key]["matrix"], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{p}: {key}.matrix: expected a 4x4 list of numbers") from None
        if m.shape != (4, 4) or not geo.is_rotation(m[:3, :3], atol=1e-6):
            raise ConfigError(f"{p}: {key}.matrix: expected a rigid 4x4 transform")
        return m

    body_T_eye, world_T_track = matrix("body_T_eye"), matrix("world_T_track")
    try:
        offset = float(data["clock_offset_s"])
    except (KeyError, TypeError, ValueError):
        raise ConfigError(f"{p}: clock_offset_s: expected a number of seconds") from None
    return CalibrationResult(str(data.get("method", "?")), body_T_eye, world_T_track, offset,
                             int(data.get("pairs", 0)),
                             float(data.get("residual_rmse_m", float("nan"))))
