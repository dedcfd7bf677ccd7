"""The figures of a small experiment: the expected panels, every axis with a unit, legible
text; and the files a run writes."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from coloc_fg.config import load_config
from coloc_fg.experiment import run_experiment
from coloc_fg.experiment.figures import (
    error_figure,
    experiment_figures,
    summary_figure,
    topdown_figure,
)
from coloc_fg.experiment.traces import RunTrace

SMALL = ["seeds=[0, 1]", "calibration.compare=[paper]", "calibration.duration_s=20",
         "scenarios=[{name: patrol, repetitions: 1}, {name: multi_user, cycles: 1}]",
         "strategies=[{name: one_time}, {name: threshold}, "
         "{name: smoothed, params: {backend: filterpy_kf}}]"]
STRATEGIES = ["one_time", "threshold", "smoothed"]


@pytest.fixture(scope="module")
def result():
    return run_experiment(load_config(None, SMALL))


def _panels(fig):
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"
            and ax.get_xlabel()]


def _legible(fig):
    texts = [t for ax in fig.axes for t in (ax.title, ax.xaxis.label, ax.yaxis.label)
             if t.get_text()]
    texts += [t for legend in fig.legends for t in legend.get_texts()]
    return min(t.get_fontsize() for t in texts)


def test_every_run_has_a_trace_and_only_the_first_of_a_scenario_its_paths(result):
    assert [(t.scenario, t.label) for t in result.traces] == [
        ("patrol", "seed 0 run 0"), ("multi_user", "seed 0 run 0"),
        ("patrol", "seed 1 run 0"), ("multi_user", "seed 1 run 0")]
    assert [t.drawn for t in result.traces] == [True, True, False, False]
    patrol = result.traces[0]
    assert patrol.strategies == STRATEGIES and patrol.users == ["user1"]
    one_time = next(s for s in patrol.series if s.strategy == "one_time")
    assert len(one_time.corrections) == 0 and len(one_time.stamps) == len(one_time.error_m)
    again = RunTrace.from_bytes(patrol.to_bytes())  # what a worker sends and a store keeps
    assert again.series[1].stamps.tolist() == patrol.series[1].stamps.tolist()
    assert abs(again.series[1].error_m - patrol.series[1].error_m).max() < 1e-6


def test_the_traced_error_is_the_one_the_metrics_report(result):
    """The figures draw the same co-location error as ``ate_rmse`` summarises."""
    ate = {(r.scenario, r.run, r.user, r.strategy): r.value for r in result.rows
           if r.metric == "ate_rmse"}
    runs = {("patrol", "seed 0 run 0"): 0, ("multi_user", "seed 0 run 0"): 0,
            ("patrol", "seed 1 run 0"): 1, ("multi_user", "seed 1 run 0"): 1}
    checked = 0
    for trace in result.traces:
        for s in trace.series:
            expected = ate[(trace.scenario, runs[(trace.scenario, trace.label)], s.user,
                            s.strategy)]
            assert np.sqrt(np.mean(s.error_m ** 2)) == pytest.approx(expected, rel=1e-6)
            checked += 1
    assert checked == 2 * (3 + 2 * 3)


def test_error_over_time_has_a_panel_per_run_and_user(result):
    multi = [t for t in result.traces if t.scenario == "multi_user"]
    fig = error_figure("multi_user", multi)
    panels = _panels(fig)
    assert len(panels) == 2 * 2  # two seeds x two users
    assert all(ax.get_xlabel() == "time [s]" and ax.get_ylabel() == "error [cm]"
               for ax in panels)
    assert all(len(ax.get_lines()) >= 3 for ax in panels)  # a line per strategy
    assert {t.get_text() for t in fig.legends[0].get_texts()} >= set(STRATEGIES)
    assert _legible(fig) >= 9
    plt.close(fig)


def test_topdown_has_a_panel_per_strategy_with_an_inset(result):
    fig = topdown_figure("patrol", result.traces[0])
    panels = [ax for ax in _panels(fig) if ax.get_xlabel() == "x [m]"]
    assert len(panels) == 3 and all(ax.get_ylabel() == "y [m]" for ax in panels)
    assert all(len(ax.child_axes) == 1 for ax in panels)  # the zoomed inset
    assert any("co-location error [cm]" in ax.get_ylabel() for ax in fig.axes)  # colour bar
    assert _legible(fig) >= 9
    plt.close(fig)


def test_summary_has_a_panel_per_metric_with_the_papers_figure(result):
    fig = summary_figure("small", result.rows, STRATEGIES)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    labels = {ax.get_ylabel() for ax in panels}
    assert {"ate_rmse [cm]", "ate_rmse_paper [cm]", "jumps [count]", "jitter [mm]",
            "remote_head_error [cm]", "remote_hand_error [cm]", "remote_jitter [mm]",
            "remote_delay [ms]"} <= labels
    assert len(panels) == 11
    assert "the paper (threshold)" in {t.get_text() for t in fig.legends[0].get_texts()}
    assert _legible(fig) >= 9
    plt.close(fig)


def test_the_files_are_named_by_scenario(result):
    files = experiment_figures("small", result.rows, result.traces, STRATEGIES)
    assert sorted(files) == ["multi_user_error.png", "multi_user_topdown.png",
                             "patrol_error.png", "patrol_topdown.png", "summary.png"]
    assert all(png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
               for png in files.values())
