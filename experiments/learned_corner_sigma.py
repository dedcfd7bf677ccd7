"""The pixel sigma that ``corner_noise: learned`` learns from the corners' misses, on a
config's runs.

    python experiments/learned_corner_sigma.py [--config configs/aruco.yaml]
        [--set KEY=VALUE ...] [--seeds 0 1 2] [--scenarios line patrol circle]

Replays each single-user run of the config (its simulation and calibration, as ``coloc-fg
run`` makes them; ``--set`` as ``coloc-fg run``'s) with ``smoothed`` on the headset camera's
corners, the sigma learned, in the graph (``gtsam_fixed_lag``) and in the Kalman filter
(``filterpy_kf``), and prints per run the sigma each ends the run with, then its mean and
range over the runs. The session runs each strategy as ``coloc-fg run`` does, so its
``ate_rmse`` is the run's (printed too, in cm). With each run: how far the calibrated clock
offset is off the simulated one, and how far each backend's offset is when the run ends,
its correction (``refine_clock``) included, both at the calibration's epoch [ms].
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from coloc_fg.clock import as_clock
from coloc_fg.config import load_config
from coloc_fg.experiment.calibrations import calibrate_run
from coloc_fg.experiment.cell import sim_config, with_oracle
from coloc_fg.experiment.plan import plan
from coloc_fg.metrics import ate_paired
from coloc_fg.session import run_session
from coloc_fg.sim import simulate
from coloc_fg.strategies import make_strategy

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "aruco.yaml"
BACKENDS = ("gtsam_fixed_lag", "filterpy_kf")


def _strategies() -> str:
    """The two strategies as a ``strategies=`` override."""
    return "strategies=[" + ", ".join(
        f"{{name: smoothed, label: {name}, params: {{backend: {name}, backend_params: "
        "{factors: corners, corner_noise: learned}}}" for name in BACKENDS) + "]"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=str(CONFIG))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--seeds", type=int, nargs="+", default=None)
    ap.add_argument("--scenarios", nargs="+", default=["line", "patrol", "circle"])
    args = ap.parse_args(argv)
    overrides = [*args.set, _strategies()] + ([f"seeds={args.seeds}"] if args.seeds else [])
    cfg = load_config(args.config, overrides)
    sigmas: dict[str, list[float]] = {name: [] for name in BACKENDS}
    print(f"the corners' sigma learned [px], the clock offset's error [ms] (and ate_rmse "
          f"[cm]), {args.config}")
    for cell in plan(cfg):
        spec = cell.scenario
        if spec.name not in args.scenarios or spec.motion == "multi_user":
            continue
        sc = simulate(spec.motion or spec.name, sim_config(cfg, spec), seed=cell.seed,
                      run=cell.run)
        (body_T_eye, clock), *_ = calibrate_run(cfg, spec, sc, cell.seed, cell.run,
                                                cell.run_id)[0]
        calibrated = as_clock(clock)
        truth = cfg.reference_model.clock.offset_at(calibrated.epoch_s)
        user = sc.users[0]
        line = (f"{spec.name} seed {cell.seed}: calibrated clock "
                f"{1000 * (calibrated.offset_s - truth):+.1f} ms;")
        for sspec in cfg.strategies:
            strategy = make_strategy(sspec.name, with_oracle(sspec.params, cfg), "strategy")
            res = run_session(user.headset.track_T_eye, user.headset.tracked, user.reference,
                              strategy, body_T_eye, clock, cfg.session.loss_timeout_s)
            status = strategy.backend.status()
            sigmas[sspec.column].append(status.corner_sigma_px)
            ate = ate_paired(user.truth.world_T_eye[res.active], res.displayed[res.active])
            line += (f"  {sspec.column} {status.corner_sigma_px:.3f} px, clock "
                     f"{1000 * (status.clock_offset_s - truth):+.1f} ms "
                     f"({100 * ate.rmse_m:.2f})")
        print(line, flush=True)
    for name, values in sigmas.items():
        if values:
            print(f"{name}: mean {np.mean(values):.3f} px, {min(values):.3f}-{max(values):.3f} "
                  f"over {len(values)} runs")


if __name__ == "__main__":
    main()
