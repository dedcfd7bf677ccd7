"""The graph's covariances predict its errors: the normalised estimation error squared
(NEES) against its 95 % chi-square band."""

from pathlib import Path

import numpy as np
from scipy.stats import chi2

from coloc_fg import geometry as geo
from coloc_fg.calibration import calibrate
from coloc_fg.config import load_config
from coloc_fg.experiment.calibrations import _recordings
from coloc_fg.experiment.cell import sim_config
from coloc_fg.sim import MocapModel, SimConfig, simulate

ROOT = Path(__file__).resolve().parents[2]


def _nees(res, truth_T, clock_truth_s):
    err = geo.log(geo.inverse(res.body_T_eye) @ truth_T)
    pose = float(err @ np.linalg.solve(res.body_T_eye_cov, err))
    return pose, ((res.clock_offset_s - clock_truth_s) / res.clock_offset_sigma_s) ** 2


def _band(nees: list[float], dof: int) -> bool:
    n = len(nees)
    return chi2.ppf(0.025, dof * n) / n < np.mean(nees) < chi2.ppf(0.975, dof * n) / n


def test_nees_of_body_T_eye_in_its_band():
    """Eight 60 s recordings (seeds 0-7, the default noise and walk, the mocap clock 137 ms
    ahead): the mean NEES of the 6-DoF body_T_eye error lies in its band (4.4 in 3.8-8.6).
    (The clock offset's is 5.5 on these, above its band: see the README.)"""
    cfg = SimConfig(duration_s=60.0, mocap=MocapModel(clock_offset_s=0.137))
    pose = []
    for seed in range(8):
        user = simulate("calibration", cfg, seed=seed).users[0]
        res = calibrate(user.headset.track_T_eye, user.reference.trajectory(), "graph",
                        tracked=user.headset.tracked)
        pose.append(_nees(res, user.truth.body_T_eye, 0.137)[0])
    assert _band(pose, 6)


def test_nees_on_the_paper_configs_calibration_recordings():
    """The calibration recordings of configs/paper.yaml's line and multi-user scenarios,
    seeds 0-2, run 0 (nine): both NEES in their bands."""
    cfg = load_config(ROOT / "configs" / "paper.yaml", ["scenarios=[{name: line}, "
                                                        "{name: multi_user}]"])
    pose, clock = [], []
    for spec in cfg.scenarios:
        for seed in cfg.seeds:
            sc = simulate(spec.motion, sim_config(cfg, spec), seed=seed)
            for user, rec in zip(sc.users, _recordings(cfg, sc, seed, 0), strict=True):
                res = calibrate(rec.headset.track_T_eye, rec.reference.trajectory("capture"),
                                "graph", tracked=rec.headset.tracked)
                p, c = _nees(res, user.truth.body_T_eye, 0.0)
                pose.append(p)
                clock.append(c)
    assert len(pose) == 9
    assert _band(pose, 6) and _band(clock, 1)
