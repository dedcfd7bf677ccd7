"""What the Dask engine buys on this machine, as ratios measured in one run.

    python benchmarks/engine.py [--json] [--paper]

- ``sweep_speedup_2_over_1``: an 8-point sweep (each the paper's 10-repetition patrol with
  every strategy, about 25 s of work) on 2 local workers against 1 (this process); the
  results are checked to be identical;
- ``overhead_per_task_s``: the scheduling cost of a trivial task on 2 local workers (200
  tasks, after the cluster has started), and ``cluster_start_s``;
- with ``--paper``: ``paper_speedup_2_over_1``, ``coloc-fg run configs/paper.yaml`` on 2
  workers against ``--workers 1`` (about 10 minutes in all), results checked identical;
- ``machine_speedup_2_over_1``: what two processes give on this machine for a perfectly
  parallel pure-Python loop, measured before and after the rest (on these shared 2-core
  machines it varies from 1.5 to 2.5);
- ``workload_speedup_2_over_1``: the ceiling for the sweep's own work: two of its cells run
  one after the other in this process, against the same two in two bare processes at once
  (no Dask), and how much slower a cell runs when both cores are busy.

Timings on these shared machines are noisy: compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from coloc_fg.config import load_config
from coloc_fg.engine import DaskEngine
from coloc_fg.experiment import plan, run_cell

ROOT = Path(__file__).resolve().parents[1]
SWEEP = {"base": None,
         "set": ["calibration.compare=[paper]", "figures=false",
                 "scenarios=[{name: patrol, repetitions: 10}]"],
         "grid": {"mocap.latency_ms": [20, 50, 70, 120],
                  "strategies.2.params.threshold_m": [0.05, 0.10]},
         "seeds": [0]}


def _timed(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], check=True, cwd=ROOT,
                   capture_output=True)
    return time.perf_counter() - t0


def _noop(x: int) -> int:
    return x


def _spin(n: int) -> int:
    total = 0
    for i in range(n):
        total += i * i % 7
    return total


def machine_ratio(n: int = 15_000_000) -> float:
    """Serial time over two-process time of two equal, perfectly parallel loops."""
    t0 = time.perf_counter()
    _spin(n)
    _spin(n)
    serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_spin, [1, 1]))
        t0 = time.perf_counter()
        list(pool.map(_spin, [n, n]))
        parallel = time.perf_counter() - t0
    return serial / parallel


def _sweep_cell(latency_ms: float) -> float:
    """Run one cell of the sweep in this process; its time [s]."""
    cfg = load_config(None, [*SWEEP["set"], f"mocap.latency_ms={latency_ms}"])
    t0 = time.perf_counter()
    run_cell(plan(cfg)[0])
    return time.perf_counter() - t0


def workload_ratio() -> tuple[float, float]:
    """Serial over parallel time of two of the sweep's cells in bare processes, and the
    slowdown of one cell when both cores are busy."""
    t0 = time.perf_counter()
    alone = [_sweep_cell(20), _sweep_cell(50)]
    serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:  # run_cell holds BLAS to one thread itself
        list(pool.map(_spin, [1, 1]))
        t0 = time.perf_counter()
        together = list(pool.map(_sweep_cell, [20, 50]))
        parallel = time.perf_counter() - t0
    return serial / parallel, sum(together) / sum(alone)


def overhead() -> tuple[float, float]:
    t0 = time.perf_counter()
    with DaskEngine(workers=2) as engine:
        started = time.perf_counter() - t0
        list(engine.run(_noop, range(20)))  # warm
        t1 = time.perf_counter()
        list(engine.run(_noop, range(200)))
        per_task = (time.perf_counter() - t1) / 200
    return started, per_task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--paper", action="store_true", help="also time configs/paper.yaml")
    args = parser.parse_args()
    out = {}
    before = machine_ratio()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        sweep = d / "sweep.yaml"
        sweep.write_text(yaml.safe_dump(SWEEP))
        one = _timed(["sweep", str(sweep), "--out", str(d / "one"), "--workers", "1",
                      "--quiet"])
        two = _timed(["sweep", str(sweep), "--out", str(d / "two"), "--workers", "2",
                      "--quiet"])
        same = filecmp.cmp(d / "one" / "results.csv", d / "two" / "results.csv", shallow=False)
        out.update(sweep_points=8, sweep_1_worker_s=round(one, 1),
                   sweep_2_workers_s=round(two, 1), sweep_speedup_2_over_1=round(one / two, 2),
                   sweep_identical=same)
        start, per_task = overhead()
        out.update(cluster_start_s=round(start, 2), overhead_per_task_s=round(per_task, 4))
        if args.paper:
            paper = str(ROOT / "configs" / "paper.yaml")
            one = _timed(["run", paper, "--out", str(d / "p1"), "--workers", "1", "--quiet"])
            two = _timed(["run", paper, "--out", str(d / "p2"), "--workers", "2", "--quiet"])
            same = all(filecmp.cmp(d / "p1" / n, d / "p2" / n, shallow=False)
                       for n in ("results.csv", "calibration.csv"))
            out.update(paper_1_worker_s=round(one, 1), paper_2_workers_s=round(two, 1),
                       paper_speedup_2_over_1=round(one / two, 2), paper_identical=same)
    ratio, slowdown = workload_ratio()
    out.update(workload_speedup_2_over_1=round(ratio, 2),
               workload_cell_slowdown_when_both_busy=round(slowdown, 2))
    out["machine_speedup_2_over_1"] = [round(before, 2), round(machine_ratio(), 2)]
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:>24}: {value}")


if __name__ == "__main__":
    main()
