"""Calibration files: what ``coloc-fg calibrate`` writes and ``coloc-fg eval --calibration``
reads (YAML: ``body_T_eye`` and ``world_T_track`` as 4x4 row lists and as position +
``quat_xyzw``, the clock (``clock_offset_s`` at ``clock_epoch_s``, ``clock_drift_ppm``), the
method, pairs and residual; from the graph also ``body_T_eye_covariance`` (6x6, rx ry rz tx
ty tz), ``clock_offset_sigma_s``, ``clock_drift_sigma_ppm`` and the ``noise`` it weighed by,
with ``noise_source``). Files without the newer keys (a constant offset, no covariance) are
read as they were meant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from .. import geometry as geo
from ..errors import ConfigError
from .graph_model import BatchParams
from .noise import params_from_summary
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
            "clock_offset_s": float(result.clock_offset_s),
            "clock_drift_ppm": float(result.clock_drift_ppm),
            "clock_epoch_s": float(result.clock_epoch_s), "pairs": int(result.pairs),
            "residual_rmse_m": float(result.residual_rmse_m)}
    if result.body_T_eye_cov is not None:
        data["body_T_eye_covariance"] = np.asarray(result.body_T_eye_cov).tolist()
    if result.clock_offset_sigma_s is not None:
        data["clock_offset_sigma_s"] = float(result.clock_offset_sigma_s)
    if result.clock_drift_sigma_ppm is not None:
        data["clock_drift_sigma_ppm"] = float(result.clock_drift_sigma_ppm)
    if result.noise is not None:
        data["noise"] = {k: float(v) for k, v in result.noise.items()}
        data["noise_source"] = result.noise_source
    data.update(extra or {})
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

    def number(key: str, default: float | None = None, required: bool = False
               ) -> float | None:
        if key not in data:
            if required:
                raise ConfigError(f"{p}: {key}: expected a number of seconds")
            return default
        try:
            value = float(data[key])
        except (TypeError, ValueError):
            raise ConfigError(f"{p}: {key}: expected a number, got {data[key]!r}") from None
        if not np.isfinite(value):
            raise ConfigError(f"{p}: {key}: expected a finite number, got {data[key]!r}")
        return value

    body_T_eye, world_T_track = matrix("body_T_eye"), matrix("world_T_track")
    cov = None
    if "body_T_eye_covariance" in data:
        try:
            cov = np.array(data["body_T_eye_covariance"], dtype=float)
        except (TypeError, ValueError):
            cov = None
        if cov is None or cov.shape != (6, 6) or not np.all(np.isfinite(cov)):
            raise ConfigError(f"{p}: body_T_eye_covariance: expected a 6x6 list of numbers")
    noise = data.get("noise")
    if noise is not None and (not isinstance(noise, dict) or not all(
            isinstance(v, int | float) for v in noise.values())):
        raise ConfigError(f"{p}: noise: expected a mapping of names to numbers")
    if noise is not None:
        try:  # the noise the graph would weigh by: known names, values it can take
            params_from_summary(noise, BatchParams())
        except ValueError as exc:
            raise ConfigError(f"{p}: noise: {str(exc).removeprefix('noise: ')}") from None
    return CalibrationResult(
        str(data.get("method", "?")), body_T_eye, world_T_track,
        number("clock_offset_s", required=True),
        int(data.get("pairs", 0)), float(data.get("residual_rmse_m", float("nan"))),
        number("clock_drift_ppm", 0.0), number("clock_epoch_s", 0.0), cov,
        number("clock_offset_sigma_s"), noise, data.get("noise_source"),
        number("clock_drift_sigma_ppm"))
