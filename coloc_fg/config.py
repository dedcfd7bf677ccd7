"""Experiment configuration: frozen dataclasses, validated once when loaded.

Only this module touches YAML. Unknown keys, wrong types and out-of-range values are a
:class:`~coloc_fg.errors.ConfigError` naming the key path (``scenarios[1].runs``) and what was
expected. ``--set key.path=value`` overrides one value (the value is read as YAML, so
``--set seeds=[0,1,2]`` and ``--set scenarios.0.runs=1`` work).
"""

from __future__ import annotations

import dataclasses
import re
import typing
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from .aruco.mapping import MappingParams
from .calibration import CalibrationMethod
from .errors import ConfigError
from .params import build_dataclass, to_plain
from .recordings import FileSpec, RecordingSpec
from .sharing import SharingSpec
from .sim.camera import ArucoModel
from .sim.headset import HeadsetModel
from .sim.mocap import MocapModel
from .sim.network import Network
from .sim.walk import WalkParams
from .strategies import registry as strategy_registry

# --- the experiment schema ----------------------------------------------------------------

Motion = Literal["line", "patrol", "circle", "multi_user", "recorded"]


@dataclass(frozen=True)
class ScenarioSpec:
    """One scenario of an experiment: a motion, run ``runs`` times per seed."""

    name: str
    motion: Motion | None = None  #: default: the name
    runs: int = 1
    repetitions: int = 10  #: single-user: repetitions of the motion in one run
    users: int = 2  #: multi_user: number of users
    cycles: int = 4  #: multi_user: fist-bump cycles per run
    duration_s: float | None = None  #: cut (or extend) the run to this length
    #: ``recorded``: the file of a person's real head motion (any reader format; its path
    #: relative to the config file), played once, with simulated SLAM and reference on top
    head_motion: FileSpec | None = None

    def __post_init__(self) -> None:
        if self.motion is None:
            if self.name not in typing.get_args(Motion):
                raise ValueError(f"scenario {self.name!r} needs a motion (one of "
                                 f"{', '.join(typing.get_args(Motion))})")
            object.__setattr__(self, "motion", self.name)
        if (self.motion == "recorded") != (self.head_motion is not None):
            raise ValueError("head_motion: a recorded scenario (motion: recorded) needs one, "
                             "and only it takes one")
        for key, most in (("runs", 1000), ("repetitions", 1000), ("users", 100),
                          ("cycles", 1000)):
            if not 1 <= getattr(self, key) <= most:
                raise ValueError(f"{key} must be in 1-{most}, got {getattr(self, key)}")
        if self.duration_s is not None and not 10.0 < self.duration_s <= 4 * 3600.0:
            raise ValueError(f"duration_s must be in (10, 14400] s, got {self.duration_s}")


@dataclass(frozen=True)
class StrategySpec:
    name: str  #: a registered strategy
    label: str | None = None  #: column name in the outputs (default: the name)
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def column(self) -> str:
        return self.label or self.name


@dataclass(frozen=True)
class CalibrationSpec:
    """How each user's ``body_T_eye`` and clock offset are obtained before the session."""

    #: a calibration method, or ``truth`` to use the simulator's
    method: CalibrationMethod | Literal["truth"] = CalibrationMethod.PAPER
    duration_s: float = 60.0  #: length of the simulated calibration recording
    #: methods compared on every calibration recording (default: all but the slower graphs;
    #: ``graph_corners`` takes a headset camera's marker corners)
    compare: list[CalibrationMethod] = field(default_factory=lambda: [
        m for m in CalibrationMethod if m.uses_pairs])
    #: multi-user runs: ``graph`` calibrates all users' recordings in one graph with one
    #: clock offset (their headsets on one clock, as the simulator's are)
    shared_clock_offset: bool = False
    #: the graph's noise: ``data`` (fitted to the calibration recording), ``model`` (its
    #: built-in constants), ``auto``: ``data`` for recordings and for simulations whose
    #: noise and drift are not the constants, ``model`` where the constants are the truth
    noise: Literal["auto", "data", "model"] = "auto"
    #: markers as the reference (``headset_camera``): map the layout's markers but its
    #: anchors from every user's calibration recording of a simulated run before
    #: calibrating, and solve the run's and the calibration's poses on the mapped layout
    #: (:mod:`coloc_fg.aruco.mapping`; a recording's frames are solved on its layout file)
    map_markers: bool = False
    mapping: MappingParams = field(default_factory=MappingParams)

    def __post_init__(self) -> None:
        if not 10.0 <= self.duration_s <= 4 * 3600.0:
            raise ValueError(f"duration_s must be in [10, 14400] s, got {self.duration_s}")


@dataclass(frozen=True)
class SessionSpec:
    loss_timeout_s: float = 0.5  #: an input lost longer than this sends the session to ERROR

    def __post_init__(self) -> None:
        if not self.loss_timeout_s > 0:
            raise ValueError(f"loss_timeout_s must be > 0, got {self.loss_timeout_s}")


@dataclass(frozen=True)
class MetricsSpec:
    perceptible_translation_m: float = 0.01  #: a per-frame step above this is a jump [m]
    perceptible_rotation_deg: float = 1.0  #: ... or above this [deg]
    jitter_cutoff_hz: float = 10.0  #: jitter = RMS of the displayed position above this

    def __post_init__(self) -> None:
        for name in ("perceptible_translation_m", "perceptible_rotation_deg",
                     "jitter_cutoff_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.jitter_cutoff_hz < 30.0:
            raise ValueError(f"jitter_cutoff_hz must be below 30 Hz (half the lowest headset "
                             f"rate), got {self.jitter_cutoff_hz}")


def _guided_walk() -> WalkParams:
    """Walking along the paper's guided circuit in VR: careful, slower than in the street."""
    return WalkParams(speed_mps=0.6, sidestep_speed_mps=0.4)


def _lab_headset() -> HeadsetModel:
    """A Quest 2 in a well-lit lab: relocalisations rarer than the simulator's default."""
    return HeadsetModel(reloc_per_min=0.05)


def _paper_scenarios() -> list[ScenarioSpec]:
    return [ScenarioSpec("line"), ScenarioSpec("patrol"), ScenarioSpec("circle"),
            ScenarioSpec("multi_user", runs=3)]


def _paper_strategies() -> list[StrategySpec]:
    return [StrategySpec("one_time"), StrategySpec("continuous"), StrategySpec("threshold"),
            StrategySpec("smoothed", params={"backend": "gtsam_fixed_lag"}),
            StrategySpec("smoothed", "smoothed_kf", {"backend": "filterpy_kf"})]


_PLAIN_NAME = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class ExperimentConfig:
    """An experiment: scenarios x seeds x strategies, on the simulator.

    The defaults are the paper's protocol (``configs/paper.yaml`` with one seed): its four
    scenarios, the three strategies of the paper's comparison, guided walking at 0.6 m/s and a
    lab-grade headset (see ``_guided_walk``, ``_lab_headset``); every other value is the
    simulator's default.
    """

    experiment: str = "paper"
    seeds: list[int] = field(default_factory=lambda: [0])
    rate_hz: float = 100.0
    scenarios: list[ScenarioSpec] = field(default_factory=_paper_scenarios)
    strategies: list[StrategySpec] = field(default_factory=_paper_strategies)
    headset: HeadsetModel = field(default_factory=_lab_headset)
    mocap: MocapModel = field(default_factory=MocapModel)
    #: what measures the users: ``mocap`` (a rigid body on each headset, :attr:`mocap`) or
    #: ``aruco`` (printed markers and cameras, :attr:`aruco`: a camera on each headset seeing
    #: markers in the room, or cameras in the room seeing a cube on each headset)
    reference: Literal["mocap", "aruco"] = "mocap"
    aruco: ArucoModel = field(default_factory=ArucoModel)
    walk: WalkParams = field(default_factory=_guided_walk)
    calibration: CalibrationSpec = field(default_factory=CalibrationSpec)
    session: SessionSpec = field(default_factory=SessionSpec)
    network: Network = field(default_factory=Network)
    sharing: SharingSpec = field(default_factory=SharingSpec)
    metrics: MetricsSpec = field(default_factory=MetricsSpec)
    figures: bool = True  #: write the figures (PNG: error over time, top-down, summary)
    rerun: bool = False  #: write a rerun recording (.rrd) of every run into recordings/
    recordings: list[RecordingSpec] = field(default_factory=list)  #: real data to evaluate

    def __post_init__(self) -> None:
        if not _PLAIN_NAME.fullmatch(self.experiment) or set(self.experiment) == {"."}:
            raise ValueError(f"experiment: expected a plain name (letters, digits, '_', '-', "
                             f"'.'; it names the results folder), got {self.experiment!r}")
        if not self.seeds:
            raise ValueError("seeds must list at least one seed")
        if any(seed < 0 for seed in self.seeds) or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds: expected distinct integers >= 0, got {self.seeds}")
        if not (self.scenarios or self.recordings) or not self.strategies:
            raise ValueError("strategies, and scenarios or recordings, must not be empty")
        if self.recordings and self.calibration.method == "truth":
            raise ValueError("calibration.method: recordings have no truth to calibrate with; "
                             "choose a calibration method")
        if self.recordings and self.calibration.method == CalibrationMethod.GRAPH_CORNERS:
            raise ValueError("calibration.method: a recording is calibrated on its reference's "
                             "poses; graph_corners runs on simulated headset cameras: choose "
                             "another method")
        if not 60.0 <= self.rate_hz <= 120.0:
            raise ValueError(f"rate_hz must be in [60, 120] Hz, got {self.rate_hz}")
        columns = [s.column for s in self.strategies]
        if len(set(columns)) != len(columns):
            raise ValueError(f"strategy labels must be unique, got {columns}")
        names = [s.name for s in self.scenarios]
        if len(set(names)) != len(names):
            raise ValueError(f"scenario names must be unique, got {names}")
        resolved = []
        for i, s in enumerate(self.strategies):
            if s.name not in strategy_registry:
                raise ValueError(f"strategies[{i}].name: unknown strategy {s.name!r}; "
                                 f"known: {', '.join(strategy_registry.names())}")
            params = strategy_registry.get(s.name).build_params(s.params,
                                                                f"strategies[{i}].params")
            if self.recordings and getattr(params, "oracle", False):
                raise ValueError(f"strategies[{i}].params.oracle: recordings have no true "
                                 "drift to hand over; use the oracle on simulated runs only")
            if self.reference == "aruco" and getattr(params, "oracle", False):
                raise ValueError(f"strategies[{i}].params.oracle: the oracle hands over the "
                                 "mocap's true noise; with reference: aruco there is none "
                                 "(the markers' noise depends on what the camera sees)")
            resolved.append(StrategySpec(s.name, s.label, to_plain(params)))
        object.__setattr__(self, "strategies", resolved)
        if self.reference == "aruco" and self.aruco.setup == "headset_camera":
            try:  # the layout's dictionary and ids (OpenCV's names)
                self.aruco.layout.build()
            except ConfigError as exc:
                raise ValueError(f"aruco.layout: {exc}") from None
        corners = [f"calibration.{key}" for key, wanted in (
            ("method", [self.calibration.method]), ("compare", self.calibration.compare))
            if CalibrationMethod.GRAPH_CORNERS in wanted]
        if corners and not (self.reference == "aruco" and self.aruco.setup == "headset_camera"):
            raise ValueError(f"{' and '.join(corners)}: graph_corners calibrates from the "
                             "corners a headset camera saw (reference: aruco, aruco.setup: "
                             f"headset_camera); this config has reference: {self.reference}"
                             + (f", aruco.setup: {self.aruco.setup}"
                                if self.reference == "aruco" else ""))
        if self.calibration.map_markers and not (self.reference == "aruco"
                                                 and self.aruco.setup == "headset_camera"):
            raise ValueError("calibration.map_markers: markers are mapped from a headset "
                             "camera's images (reference: aruco, aruco.setup: headset_camera)"
                             f"; this config has reference: {self.reference}"
                             + (f", aruco.setup: {self.aruco.setup}"
                                if self.reference == "aruco" else ""))
        if self.reference == "aruco" and self.aruco.setup == "room_cameras":
            # every user's cube has its ids (the room's markers are not used)
            users = max((s.users for s in self.scenarios if s.name == "multi_user"), default=1)
            self.aruco.cube.layout(users - 1)

    @property
    def reference_model(self) -> MocapModel | ArucoModel:
        """The model of the simulated reference (:attr:`reference`)."""
        return self.aruco if self.reference == "aruco" else self.mocap


# --- loading ------------------------------------------------------------------------------


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """What a YAML error says, on one line (with the column, for one-line input)."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    return f"{problem} at column {mark.column + 1}" if mark is not None else problem


def _parse_override(text: str) -> tuple[list[str], Any]:
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {text!r}: expected key.path=value")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {text!r}: the value is not valid YAML ({_yaml_problem(exc)})"
                          ) from None
    return key.strip().split("."), value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """``data`` with each ``key.path=value`` set (numeric parts index lists)."""
    for text in overrides:
        parts, value = _parse_override(text)
        node: Any = data
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            where = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(f"--set {text!r}: {where}: expected a list index below "
                                      f"{len(node)}")
                idx = int(part)
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    if not isinstance(node.get(part), (dict, list)):
                        node[part] = {}
                    node = node[part]
            else:
                raise ConfigError(f"--set {text!r}: {where}: cannot set inside {node!r}")
    return data


def load_config(path: str | Path | None, overrides: Sequence[str] = ()) -> ExperimentConfig:
    """Read a YAML experiment file (or the built-in defaults for None), apply overrides,
    validate. Errors name the file and the key path."""
    data: Any = {}
    where = "built-in defaults"
    if path is not None:
        p = Path(path)
        where = str(p)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"{p}: no such file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{p}: cannot be read ({exc})") from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = f":{mark.line + 1}" if mark is not None else ""
            problem = getattr(exc, "problem", None) or str(exc)
            raise ConfigError(f"{p}{line}: not valid YAML ({problem})") from None
        if data is None:
            warnings.warn(f"{p} holds no settings: running the built-in defaults",
                          stacklevel=2)
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{p}: expected a mapping of settings at the top level")
    try:
        config = build_dataclass(ExperimentConfig, data)
        if overrides:
            # overrides act on the resolved config, so list indices reach defaults too
            config = build_dataclass(ExperimentConfig,
                                     apply_overrides(to_plain(config), overrides))
        base = Path(path).resolve().parent if path is not None else Path.cwd()
        return _resolve_paths(config, base)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _resolve_paths(config: ExperimentConfig, base: Path) -> ExperimentConfig:
    """Recording and recorded-motion paths made absolute (relative ones are relative to the
    config file). A missing recording is an error; a scenario whose recorded head motion is
    missing is skipped with a warning that names it (a config of simulations still runs on a
    machine without the real data)."""
    def resolved(spec, where: str):
        p = Path(spec.path)
        p = p if p.is_absolute() else (base / p).resolve()
        if not p.exists():
            raise ConfigError(f"{where}.path: no such file: {p}")
        return dataclasses.replace(spec, path=str(p))

    recordings = [dataclasses.replace(rec, **{
        key: resolved(spec, f"recordings[{i}].{key}") for key, spec in rec.files().items()})
        for i, rec in enumerate(config.recordings)]
    scenarios = []
    for i, sc in enumerate(config.scenarios):
        if sc.head_motion is None:
            scenarios.append(sc)
            continue
        try:
            scenarios.append(dataclasses.replace(sc, head_motion=resolved(
                sc.head_motion, f"scenarios[{i}].head_motion")))
        except ConfigError as exc:  # real data that is not here: skipped, and said so
            warnings.warn(f"{exc}; scenario {sc.name!r} skipped", UserWarning, stacklevel=2)
    if config.scenarios and not scenarios and not recordings:
        raise ConfigError("scenarios: none is left to run (their recorded head motions are "
                          "missing)")
    return dataclasses.replace(config, recordings=recordings, scenarios=scenarios)


def dump_config(config: ExperimentConfig) -> str:
    """The fully resolved config as YAML (every default filled in)."""
    return yaml.safe_dump(to_plain(config), sort_keys=False)
