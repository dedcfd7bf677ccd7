"""Estimators keep their own models: nothing of the simulator reaches them except through the
oracle, which is named so and never a default."""

import ast
from pathlib import Path

import numpy as np
import pytest

from coloc_fg.backends import make_backend
from coloc_fg.calibration.graph import BatchParams
from coloc_fg.config import load_config
from coloc_fg.drift import DriftModel
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment
from coloc_fg.experiment.cell import with_oracle
from coloc_fg.sim import HeadsetModel
from coloc_fg.strategies import make_strategy

PACKAGE = Path(__file__).resolve().parents[2] / "coloc_fg"
ESTIMATORS = [PACKAGE / "drift.py", PACKAGE / "backends", PACKAGE / "strategies",
              PACKAGE / "calibration"]
#: what the estimators assume of a Quest 2 (coloc_fg/drift.py), written out here so that a
#: change of the simulator's defaults cannot move them unnoticed
QUEST2 = DriftModel(pos_rw_per_sqrt_s=0.001, pos_rw_per_sqrt_m=0.004,
                    yaw_rw_per_sqrt_s_deg=0.01, yaw_rw_per_sqrt_m_deg=0.05,
                    vertical_factor=0.3)
FOUR_X = ["headset.pos_rw_per_sqrt_s=0.004", "headset.pos_rw_per_sqrt_m=0.016",
          "headset.yaw_rw_per_sqrt_s_deg=0.04", "headset.yaw_rw_per_sqrt_m_deg=0.2"]


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            out.add("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_no_estimator_imports_the_simulator():
    files = [f for p in ESTIMATORS for f in ([p] if p.is_file() else p.rglob("*.py"))]
    assert len(files) > 10
    for f in files:
        sim = {m for m in _imports(f) if m.lstrip(".").split(".")[0] == "sim"
               or m.startswith("coloc_fg.sim")}
        assert not sim, f"{f.relative_to(PACKAGE)} imports the simulator: {sim}"


def test_estimator_defaults_are_their_own():
    assert DriftModel() == QUEST2
    for name in ("gtsam_fixed_lag", "filterpy_kf"):
        assert make_backend(name).drift == QUEST2
    assert BatchParams().drift == QUEST2
    # a different simulated headset leaves them where they are
    faster = HeadsetModel(pos_rw_per_sqrt_s=0.004, yaw_rw_per_sqrt_m_deg=0.2)
    assert faster.drift != QUEST2 and make_backend("gtsam_fixed_lag").drift == QUEST2


def test_a_strategy_sets_its_backends_drift():
    cfg = load_config(None, ["strategies.3.params.backend_params.drift.pos_rw_per_sqrt_s=0.004"])
    spec = cfg.strategies[3]
    strategy = make_strategy(spec.name, spec.params)
    assert strategy.build_params(spec.params).backend_params["drift"]["pos_rw_per_sqrt_s"] \
        == 0.004
    with pytest.raises(ConfigError, match=r"backend_params.drift.yaw_rw_per_sqrt_m_deg: "
                                          r"expected a number"):
        load_config(None, ["strategies.3.params.backend_params.drift.yaw_rw_per_sqrt_m_deg=x"])


def test_the_oracle_hands_over_the_simulators_drift_and_noise_and_nothing_else():
    cfg = load_config(None, [*FOUR_X, "strategies.3.params.oracle=true",
                             "mocap.noise_pos_m=0.002", "mocap.noise_rot_deg=0.4"])
    oracle, plain = cfg.strategies[3].params, cfg.strategies[4].params
    assert with_oracle(plain, cfg) is plain
    handed = with_oracle(oracle, cfg)["backend_params"]
    assert DriftModel(**handed["drift"]) == cfg.headset.drift
    assert handed["adaptive"] is False and oracle["backend_params"]["adaptive"] is True
    # a measurement's eye: the mocap's and the headset's noise, and the mocap's rotation noise
    # on the 10.8 cm lever from body to eye
    lever = np.linalg.norm(cfg.mocap.offset_pos_m)
    assert handed["meas_pos_m"] == pytest.approx(np.sqrt(
        0.002**2 + cfg.headset.noise_pos_m**2 + (np.radians(0.4) * lever) ** 2))
    assert handed["meas_yaw_deg"] == pytest.approx(np.hypot(0.4, cfg.headset.noise_rot_deg))
    truth = {"drift", "adaptive", "meas_pos_m", "meas_yaw_deg"}
    assert {k: v for k, v in handed.items() if k not in truth} == \
        {k: v for k, v in oracle["backend_params"].items() if k not in truth}
    assert cfg.strategies[3].params["oracle"] and not plain["oracle"]  # never a default
    with pytest.raises(ConfigError, match=r"strategies\[3\].params.oracle: recordings have no "
                                          "true drift"):
        load_config(None, ["strategies.3.params.oracle=true",
                           "recordings=[{name: r, headset: {path: x.csv, format: tum}, "
                           "mocap: {path: y.csv, format: tum}}]"])


def test_the_oracle_helps_when_the_drift_is_not_what_the_estimator_assumes():
    """Drift 4x the assumed, seed 0, a 3-repetition line: knowing the truth lowers the
    co-location error."""
    cfg = load_config(None, [*FOUR_X, "seeds=[0]", "calibration.method=truth",
                             "calibration.compare=[]", "figures=false",
                             "scenarios=[{name: line, repetitions: 3}]",
                             "strategies=[{name: smoothed}, {name: smoothed, label: oracle, "
                             "params: {oracle: true}}]"])
    rows = run_experiment(cfg).rows
    ate = {r.strategy: r.value for r in rows if r.metric == "ate_rmse"}
    assert ate["oracle"] < ate["smoothed"]
