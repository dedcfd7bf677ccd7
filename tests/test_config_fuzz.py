"""Configs mutated from the schema, one value at a time: each loads and runs, or fails with
one ColocError naming what is wrong; never another exception."""

import math
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coloc_fg.config import dump_config, load_config
from coloc_fg.errors import ColocError
from coloc_fg.experiment import plan, run_cell
from coloc_fg.params import to_plain

BASE = ["calibration.compare=[paper]", "calibration.duration_s=15", "figures=false",
        "scenarios=[{name: patrol, repetitions: 1, duration_s: 15}]",
        "strategies=[{name: one_time}, {name: threshold}, {name: smoothed}]"]
VALUES = [-1, 0, 0.5, 3, 25, 1e9, -1e9, math.nan, math.inf, "x", "", [], {}, None, True,
          [1, 2], {"a": 1}]


def _leaves(node, path=()):
    """Every key path of plain data down to its values (and the lists themselves)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list):
        yield path
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    else:
        yield path


PLAIN = to_plain(load_config(None, BASE))
PATHS = sorted(set(_leaves(PLAIN)), key=str)


def _set(node, path, value):
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


@pytest.fixture(scope="module")
def base_yaml():
    return dump_config(load_config(None, BASE))


def test_the_base_config_runs(base_yaml, tmp_path):
    (tmp_path / "c.yaml").write_text(base_yaml)
    cfg = load_config(tmp_path / "c.yaml")
    assert len(run_cell(plan(cfg)[0]).rows) > 20


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=st.sampled_from(VALUES))
def test_a_mutated_config_runs_or_is_one_colocerror(tmp_path, base_yaml, path, value):
    data = yaml.safe_load(base_yaml)
    _set(data, path, value)
    file = tmp_path / "c.yaml"
    file.write_text(yaml.safe_dump(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            cfg = load_config(file)
            for cell in plan(cfg)[:1]:
                run_cell(cell)
        except ColocError as exc:
            assert "\n" not in str(exc).strip()
