"""``coloc-fg run`` (an experiment config), ``coloc-fg sweep`` (many) and ``coloc-fg compare``
(the statistics of their results)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from ..compare import compare_folder, format_comparison, mapping_summary, write_comparison
from ..config import dump_config, load_config
from ..engine import make_engine
from ..errors import ConfigError
from ..experiment import CellStore, plan, run_experiment, write_outputs
from ..output_folder import OutputFolder
from ..sweep import collect, load_sweep, pending_cells, run_sweep
from .signals import start_engine


def _add_engine_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes (default: one per core; 1: in this process, one "
                   "cell after another)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://host:8786")


def _add_run(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run an experiment config: every strategy side by side",
        description="Run an experiment (scenarios x seeds x strategies) and print the tables "
        "of the paper's Tables 1 and 2, one column per strategy. Without CONFIG the built-in "
        "defaults run (the paper's protocol, one seed).",
    )
    p.add_argument("config", nargs="?", help="experiment YAML file (default: built-in)")
    p.add_argument("--out", help="results folder (default: results/<experiment>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value, e.g. --set seeds=[0,1,2] (repeatable)")
    p.add_argument("--force", action="store_true",
                   help="replace the results in an --out folder made by coloc-fg (only the "
                   "files it wrote there)")
    p.add_argument("--resume", action="store_true",
                   help="finish an interrupted run in --out: reuse the cells it finished, "
                   "compute the rest (the same config)")
    p.add_argument("--rerun", action="store_true",
                   help="write a rerun recording of every run into OUT/recordings/ (as "
                   "rerun: true in the config; open them with coloc-fg view OUT)")
    _add_engine_arguments(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config, args.set + (["rerun=true"] if args.rerun else []))
    folder = OutputFolder.open(Path(args.out or f"results/{cfg.experiment}"), force=args.force,
                               resume=args.resume)
    cells = plan(cfg)
    try:
        folder.begin(dump_config(cfg))
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=len(cells), unit="cell", file=sys.stderr)

        def progress(cell, result) -> None:
            if bar is not None:
                bar.set_description(cell.label)
                bar.update(1)

        with start_engine(lambda: make_engine(args.workers, args.scheduler)) as engine:
            result = run_experiment(cfg, on_cell=progress, store=CellStore(folder),
                                    engine=engine)
        if bar is not None:
            bar.close()
        tables = write_outputs(folder.staging, cfg, result.rows, result.calibration_rows,
                               result.traces, result.recordings)
        written = folder.publish()
    except BaseException:
        kept = folder.abandon()
        if kept:
            print(f"coloc-fg: {kept} of {len(cells)} cells finished are kept in {folder.path}; "
                  "run the same command with --resume to finish", file=sys.stderr)
        raise
    if result.reused:
        print(f"resumed: {result.reused} of {len(cells)} cells reused from {folder.path}",
              file=sys.stderr)
    print(tables)
    print(f"wrote {len(result.rows)} rows; files: " + ", ".join(str(f) for f in written))
    return 0


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a parameter sweep: every combination of a grid of config values",
        description="Run every point of a sweep file (a base config, overrides, a grid, "
        "values zipped together, seeds) on local worker processes or a Dask cluster. "
        "DIR/results.csv has one more column per swept key.",
    )
    p.add_argument("sweep", help="sweep YAML file")
    p.add_argument("--out", help="results folder (default: results/<sweep file name>)")
    p.add_argument("--force", action="store_true",
                   help="replace a sweep's results folder (only what coloc-fg wrote there)")
    p.add_argument("--resume", action="store_true",
                   help="skip the points finished in --out and rerun the failed ones")
    _add_engine_arguments(p)
    p.add_argument("--slurm", nargs="+", metavar="KEY=VALUE",
                   help="start the workers as SLURM jobs (dask-jobqueue), e.g. --slurm "
                   "jobs=8 cores=2 memory=8GB walltime=01:00:00 queue=normal")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def _slurm_options(items: list[str] | None) -> dict | None:
    if items is None:
        return None
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--slurm {item!r}: expected KEY=VALUE")
        out[key] = yaml.safe_load(value)
    return out


def _cmd_sweep(args: argparse.Namespace) -> int:
    sweep = load_sweep(args.sweep)
    folder = OutputFolder.open(Path(args.out or f"results/{Path(args.sweep).stem}"),
                               force=args.force, resume=args.resume, kept_cells=True)
    try:
        with start_engine(lambda: make_engine(args.workers, args.scheduler,
                                              _slurm_options(args.slurm))) as engine:
            bar = None
            if not args.quiet and sys.stderr.isatty():
                from tqdm import tqdm

                bar = tqdm(total=pending_cells(sweep, folder), unit="cell", file=sys.stderr)

            def progress(cell) -> None:
                if bar is not None:
                    bar.set_description(cell.label)
                    bar.update(1)

            result = run_sweep(sweep, folder, engine, on_cell=progress)
            if bar is not None:
                bar.close()
        rows, failed = collect(sweep, folder, folder.staging)
        written = folder.publish()
    except BaseException:
        folder.abandon()
        raise
    print(f"{len(sweep.points)} points on {engine.describe()}: {result.done} computed, "
          f"{result.reused} finished before, {failed} failed; {rows} rows; files: "
          + ", ".join(str(f) for f in written))
    for pid, error in result.failed.items():
        print(f"coloc-fg: point {pid} failed: {error}", file=sys.stderr)
    return 1 if failed else 0


def _add_compare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare",
        help="which strategy wins: means with bootstrap intervals, paired tests",
        description="Per scenario (and per swept value) each strategy's mean of a metric "
        "with a 95 %% bootstrap interval over seeds and runs, and its paired difference to "
        "the baseline on the same runs with a Wilcoxon signed-rank p-value, Holm-corrected. "
        "Prints the table (and the marker mapping's errors, if markers were mapped); writes "
        "DIR/compare_<metric>.csv and .png.",
    )
    p.add_argument("dir", help="a results folder of coloc-fg run or coloc-fg sweep")
    p.add_argument("--metric", default="ate_rmse", help="default: ate_rmse")
    p.add_argument("--baseline", default="threshold", help="default: threshold")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    table = compare_folder(folder, args.metric, args.baseline)
    print(format_comparison(table))
    mapping = mapping_summary(folder, table.keys)
    if mapping:
        print("\n" + "\n".join(mapping).rstrip())
    written = write_comparison(folder, table)
    print("wrote " + ", ".join(str(f) for f in written))
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_run(sub)
    _add_sweep(sub)
    _add_compare(sub)
