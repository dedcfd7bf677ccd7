import dataclasses
import warnings

import pytest

from coloc_fg.config import ExperimentConfig, apply_overrides, dump_config, load_config
from coloc_fg.errors import ConfigError

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_paper_config_loads_and_equals_the_defaults_but_for_seeds():
    """configs/paper.yaml is the built-in defaults with three seeds, the graph among the
    calibrations compared and the recorded gameplay head motion beside the synthetic paths
    (skipped, with a warning, where ../shared/data is not there)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the gameplay recording may be absent
        cfg = load_config(ROOT / "configs" / "paper.yaml")
    assert cfg.seeds == [0, 1, 2]
    names = [s.name for s in cfg.scenarios]
    assert names[:4] == ["line", "patrol", "circle", "multi_user"]
    assert names[4:] in ([], ["gameplay"])
    assert cfg.scenarios[3].runs == 3 and cfg.scenarios[3].users == 2
    assert [s.column for s in cfg.strategies] == ["one_time", "continuous", "threshold",
                                                  "smoothed", "smoothed_kf"]
    assert cfg.strategies[2].params == {"threshold_m": 0.1, "compare_raw_body": False,
                                        "check_stale": False, "level": True}
    # the built-in defaults are the paper's protocol with one seed, and compare the quick
    # calibration methods only (not the factor graph, which takes seconds per user)
    assert cfg.calibration.compare[-1] == "graph"
    quick = dataclasses.replace(cfg, seeds=[0], scenarios=cfg.scenarios[:4],
                                calibration=dataclasses.replace(
                                    cfg.calibration, compare=cfg.calibration.compare[:-1]))
    assert dump_config(quick) == dump_config(ExperimentConfig())


def test_resolved_config_round_trips(tmp_path):
    cfg = load_config(None, ["seeds=[4, 5]", "scenarios.0.runs=2",
                             "strategies.2.params.threshold_m=0.2"])
    path = tmp_path / "resolved.yaml"
    path.write_text(dump_config(cfg))
    assert load_config(path) == cfg
    assert cfg.scenarios[0].runs == 2 and cfg.strategies[2].params["threshold_m"] == 0.2


@pytest.mark.parametrize(("text", "message"), [
    ("seeds: 3\n", "seeds: expected a list, got 3"),
    ("rate_hz: 200\n", "rate_hz must be in [60, 120] Hz"),
    ("scenarios:\n  - {name: line, runs: two}\n", "scenarios[0].runs: expected an integer"),
    ("scenarios:\n  - {name: walk}\n", "scenarios[0]: scenario 'walk' needs a motion"),
    ("headset: {noise_pos_m: -1}\n", "headset: HeadsetModel.noise_pos_m must be"),
    ("mocap: {latency_jitter_ms: x}\n", "mocap.latency_jitter_ms: expected a number"),
    ("walk: {speed: 1}\n", "walk.speed: unknown key"),
    ("figures: yes please\n", "figures: expected true or false"),
    ("strategies:\n  - {name: threshold, params: {threshold_m: 0}}\n",
     "strategies[0].params: threshold_m must be > 0"),
    ("calibration: {method: magic}\n",
     "calibration.method: expected one of 'paper', 'shah', 'li', 'tsai', 'park', 'horaud', "
     "'andreff', 'daniilidis', 'graph', 'graph_corners', 'truth', got 'magic'"),
    ("calibration: {compare: [truth]}\n", "calibration.compare[0]: expected one of 'paper'"),
    ("strategies:\n  - {name: smoothed, params: {backend: kalman}}\n",
     "strategies[0].params.backend: unknown estimator backend 'kalman'; known: filterpy_kf"),
    ("strategies:\n  - {name: smoothed, params: {backend_params: {lag_s: -1}}}\n",
     "strategies[0].params.backend_params: need 0 < keyframe_s <= lag_s"),
    ("strategies:\n  - {name: smoothed, params: {backend_params: {robust: l2}}}\n",
     "strategies[0].params.backend_params.robust: expected one of 'huber', 'cauchy', got 'l2'"),
    ("[1, 2]\n", "expected a mapping of settings at the top level"),
    ("seeds: [0\n", "not valid YAML"),
    ("experiment: ../x\n", "experiment: expected a plain name"),
    ("experiment: ..\n", "experiment: expected a plain name"),
])
def test_bad_configs_name_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value).startswith(str(path))
    assert message in str(info.value)


def test_override_errors():
    with pytest.raises(ConfigError, match="expected key.path=value"):
        apply_overrides({}, ["seeds"])
    with pytest.raises(ConfigError, match="list index below 4"):
        load_config(None, ["scenarios.7.runs=1"])
    with pytest.raises(ConfigError, match="walk.speed_mps: expected a number"):
        load_config(None, ["walk.speed_mps=fast"])


@pytest.mark.parametrize("method, message", [
    ("truth", "recordings have no truth"),
    ("graph_corners", "a recording is calibrated on its reference's poses"),
])
def test_recordings_cannot_use_the_simulators_truth_nor_corners(tmp_path, method, message):
    rec = tmp_path / "r.txt"
    rec.write_text("0 0 0 0 0 0 0 1\n")
    path = tmp_path / "rec.yaml"
    path.write_text(f"scenarios: []\ncalibration: {{method: {method}}}\nrecordings:\n"
                    f"  - {{name: r, headset: {{path: {rec}, format: tum}}, "
                    f"mocap: {{path: {rec}, format: tum}}}}\n")
    with pytest.raises(ConfigError, match=message):
        load_config(path)
