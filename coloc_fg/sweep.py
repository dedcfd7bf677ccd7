"""Parameter sweeps: many configs from one, run as cells on one engine.

A sweep file (YAML) has these keys::

    base: configs/paper.yaml        # a config path (relative to the sweep file), or null
    set: ["calibration.compare=[paper]"]   # overrides applied to base, as --set takes them
    grid:                           # every combination of the listed values
      mocap.latency_ms: [20, 70, 120]
      strategies.2.params.threshold_m: [0.05, 0.10]
    zip:                            # values that vary together (equal-length lists)
      walk.speed_mps: [0.4, 0.6]
      walk.sidestep_speed_mps: [0.3, 0.4]
    seeds: [0, 1, 2, 3]             # replaces the base's seeds

Each combination is a *point*: one resolved config, identified by a hash of it. An unknown key,
a key path the config does not have, unequal ``zip`` lengths, or a point whose config is
invalid are errors on load, naming the file and the key.

Running (:func:`run_sweep`): every experiment cell of every point is a task on the engine;
when a point's cells are all done its folder ``DIR/cells/<id>/`` is written at once
(``config.resolved.yaml`` and ``results.csv``/``calibration.csv``, with ``figures/`` and
``recordings/`` if its config asks for them, or ``error.txt`` if a cell failed: a failing
point does not stop the sweep). ``--resume`` skips the finished points
and reruns the failed ones. The outputs: ``DIR/results.csv`` and ``DIR/calibration.csv`` (the
tidy rows of every point with one more column per swept key, named by its key path),
``DIR/points.csv`` (each point's id, values and status) and ``DIR/sweep.resolved.yaml``.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .config import ExperimentConfig, dump_config, load_config
from .engine import Engine
from .errors import ConfigError
from .experiment import CALIBRATION_COLUMNS, COLUMNS, Cell, CellResult, RunTrace, plan
from .experiment.cell import recording_name, reissue, run_cell
from .experiment.figures import experiment_figures
from .experiment.rows import CalibrationRow, Row, parse_rows, rows_csv
from .output_folder import OutputFolder
from .params import build_dataclass, to_plain

KEYS = ("base", "set", "grid", "zip", "seeds")


@dataclass(frozen=True)
class SweepPoint:
    id: str  #: 16 hex digits of a hash of the resolved config
    values: dict[str, Any]  #: swept key path -> value
    config: ExperimentConfig


@dataclass(frozen=True)
class Sweep:
    path: Path
    definition: dict[str, Any]  #: the file's keys, ``base`` made absolute
    keys: list[str]  #: the swept key paths: the grid's, then the zip's
    points: list[SweepPoint]


def _key_exists(data: Any, key: str) -> str | None:
    """Why ``key`` (dotted, list indices as numbers) is not a key path of ``data``."""
    node = data
    for depth, part in enumerate(key.split(".")):
        where = ".".join(key.split(".")[:depth]) or "the config"
        if isinstance(node, dict):
            if part not in node:
                return f"{where} has no key {part!r} (it has: {', '.join(map(str, node))})"
            node = node[part]
        elif isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return f"{where} is a list of {len(node)}; {part!r} is not an index of it"
            node = node[int(part)]
        else:
            return f"{where} is a value, not a mapping or a list"
    return None


def _set(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node: Any = data
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = copy.deepcopy(value)
    else:
        node[last] = copy.deepcopy(value)


def _definition(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: not a readable sweep file ({' '.join(str(exc).split())})"
                          ) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with keys {', '.join(KEYS)}")
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise ConfigError(f"{path}: {unknown[0]}: unknown key; expected one of "
                          f"{', '.join(KEYS)}")
    out = {"base": data.get("base"), "set": data.get("set") or [],
           "grid": data.get("grid") or {}, "zip": data.get("zip") or {},
           "seeds": data.get("seeds")}
    if out["base"] is not None:
        if not isinstance(out["base"], str):
            raise ConfigError(f"{path}: base: expected a config path or null")
        out["base"] = str((path.parent / out["base"]).resolve())
    if not isinstance(out["set"], list) or not all(isinstance(s, str) for s in out["set"]):
        raise ConfigError(f"{path}: set: expected a list of key.path=value overrides")
    for name in ("grid", "zip"):
        block = out[name]
        if not isinstance(block, dict) or not all(
                isinstance(v, list) and v for v in block.values()):
            raise ConfigError(f"{path}: {name}: expected key paths, each with a non-empty "
                              "list of values")
    lengths = {len(v) for v in out["zip"].values()}
    if len(lengths) > 1:
        raise ConfigError(f"{path}: zip: the lists must have equal lengths, got "
                          + ", ".join(f"{k}: {len(v)}" for k, v in out["zip"].items()))
    both = set(out["grid"]) & set(out["zip"])
    if both:
        raise ConfigError(f"{path}: {sorted(both)[0]}: in both grid and zip")
    return out


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file, and resolve every point's config."""
    p = Path(path)
    d = _definition(p)
    try:
        base = load_config(d["base"], d["set"])
    except ConfigError as exc:
        raise ConfigError(f"{p}: base: {exc}") from None
    plain = to_plain(base)
    if d["seeds"] is not None:
        plain["seeds"] = d["seeds"]
    for block in ("grid", "zip"):
        for key in d[block]:
            why = _key_exists(plain, str(key))
            if why is not None:
                raise ConfigError(f"{p}: {block}.{key}: no such key in the config: {why}")
    keys = [*map(str, d["grid"]), *map(str, d["zip"])]
    zipped = list(zip(*d["zip"].values(), strict=True)) or [()]
    points, seen = [], {}
    for combo in itertools.product(*d["grid"].values(), zipped):
        values = dict(zip(keys, [*combo[:-1], *combo[-1]], strict=True))
        data = copy.deepcopy(plain)
        for key, value in values.items():
            _set(data, key, value)
        try:
            config = build_dataclass(ExperimentConfig, data)
        except ConfigError as exc:
            raise ConfigError(f"{p}: the point {_label(values)}: {exc}") from None
        pid = hashlib.sha256(dump_config(config).encode()).hexdigest()[:16]
        if pid in seen:
            raise ConfigError(f"{p}: the points {_label(seen[pid])} and {_label(values)} are "
                              "the same config")
        seen[pid] = values
        points.append(SweepPoint(pid, values, config))
    return Sweep(p, d, keys, points)


def _label(values: dict[str, Any]) -> str:
    return "{" + ", ".join(f"{k}={_cell(v)}" for k, v in values.items()) + "}" \
        if values else "{}"


def _cell(value: Any) -> str:
    """A swept value as a CSV field."""
    return value if isinstance(value, str) else json.dumps(value)


# --- running -------------------------------------------------------------------------------


@dataclass
class SweepResult:
    done: int = 0  #: points computed now
    reused: int = 0  #: points finished before (``--resume``)
    failed: dict[str, str] = field(default_factory=dict)  #: point id -> its error


def _point_files(point: SweepPoint, cells: list[Cell], results: list[CellResult]
                 ) -> dict[str, bytes]:
    """A point's files: its config, rows, and the figures and recordings its config asks
    for (in ``figures/`` and ``recordings/``, as a run writes them)."""
    cfg = point.config
    rows = [r for c in results for r in c.rows]
    files = {"config.resolved.yaml": dump_config(cfg).encode(),
             "results.csv": rows_csv(rows, COLUMNS).encode(),
             "calibration.csv": rows_csv([r for c in results for r in c.calibration_rows],
                                         CALIBRATION_COLUMNS).encode()}
    if cfg.figures:
        traces = [RunTrace.from_bytes(c.trace) for c in results if c.trace is not None]
        for name, png in experiment_figures(cfg.experiment, rows, traces,
                                            [s.column for s in cfg.strategies]).items():
            files[f"figures/{name}"] = png
    for cell, result in zip(cells, results, strict=True):
        if result.recording is not None:
            files[f"recordings/{recording_name(cell)}"] = result.recording
    return files


def _pending(sweep: Sweep, folder: OutputFolder) -> list[SweepPoint]:
    """The points not finished in ``folder`` (never run, or failed)."""
    out = []
    for point in sweep.points:
        files = folder.read_cell(point.id)
        if files is None or "results.csv" not in files or "error.txt" in files:
            out.append(point)
    return out


def pending_cells(sweep: Sweep, folder: OutputFolder) -> int:
    """How many cells :func:`run_sweep` will run (for a progress bar)."""
    return sum(len(plan(point.config)) for point in _pending(sweep, folder))


def run_sweep(sweep: Sweep, folder: OutputFolder, engine: Engine,
              on_point: Callable[[SweepPoint, str | None], None] | None = None,
              on_cell: Callable[[Cell], None] | None = None) -> SweepResult:
    """Run the points not finished in ``folder`` (see the module docstring); ``on_cell``
    sees each cell as it finishes, ``on_point`` each point (and its error, if it failed)."""
    pending = _pending(sweep, folder)
    out = SweepResult(reused=len(sweep.points) - len(pending))
    cells = [plan(point.config) for point in pending]
    tasks = sorted(((k, i) for k, point_cells in enumerate(cells)
                    for i in range(len(point_cells))), key=lambda ki: -cells[ki[0]][ki[1]].cost)
    outcomes: list[list[Any]] = [[None] * len(c) for c in cells]
    left = [len(c) for c in cells]
    for t, outcome in engine.run(run_cell, [cells[k][i] for k, i in tasks]):
        k, i = tasks[t]
        outcomes[k][i] = outcome
        if on_cell is not None:
            on_cell(cells[k][i])
        if not isinstance(outcome, BaseException):
            reissue(outcome)
        left[k] -= 1
        if left[k]:
            continue
        point, done = pending[k], outcomes[k]
        errors = [o for o in done if isinstance(o, BaseException)]
        if errors:
            message = " ".join(str(errors[0]).split()) or type(errors[0]).__name__
            out.failed[point.id] = message
            folder.write_cell(point.id, {
                "config.resolved.yaml": dump_config(point.config).encode(),
                "error.txt": (message + "\n").encode()})
        else:
            folder.write_cell(point.id, _point_files(point, cells[k], done))
            out.done += 1
        if on_point is not None:
            on_point(point, out.failed.get(point.id))
    return out


def collect(sweep: Sweep, folder: OutputFolder, into: Path) -> tuple[int, int]:
    """Write the sweep's tables into ``into`` from the points' folders; returns the numbers
    of rows and of failed points."""
    keys = sweep.keys
    found: dict[str, tuple[list, list[list[str]]]] = {"results.csv": ([], []),
                                                      "calibration.csv": ([], [])}
    status = []
    for point in sweep.points:
        files = folder.read_cell(point.id) or {}
        extra = [_cell(point.values[k]) for k in keys]
        if "error.txt" in files or "results.csv" not in files:
            error = files.get("error.txt", b"not run\n").decode().strip()
            status.append([point.id, *extra, "failed", error])
            continue
        status.append([point.id, *extra, "ok", ""])
        for name, (rows, extras) in found.items():
            kind = Row if name == "results.csv" else CalibrationRow
            got = parse_rows(files[name].decode(), kind, folder.cells / point.id / name)
            rows.extend(got)
            extras.extend([extra] * len(got))
    for name, columns in (("results.csv", COLUMNS), ("calibration.csv", CALIBRATION_COLUMNS)):
        rows, extras = found[name]
        (into / name).write_text(rows_csv(rows, (*columns, *keys), extras), newline="")
    (into / "points.csv").write_text(_table(["point", *keys, "status", "error"], status),
                                     newline="")
    resolved = {**sweep.definition, "points": [
        {"id": p.id, "values": p.values} for p in sweep.points]}
    (into / "sweep.resolved.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
    return len(found["results.csv"][0]), sum(line[-2] == "failed" for line in status)


def _table(header: list[str], lines: list[list[str]]) -> str:
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\r\n")
    writer.writerow(header)
    writer.writerows(lines)
    return out.getvalue()
