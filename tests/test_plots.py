"""The figure primitives: a long series drawn by its upper envelope keeps every peak; the
inset goes where the path is not; a wide spread of values gets a logarithmic axis."""

import matplotlib.pyplot as plt
import numpy as np

from coloc_fg import plots


def test_the_envelope_keeps_the_largest_value_of_each_bin():
    t = np.arange(0, 10, 0.01)
    v = np.abs(np.sin(t)) * 0.01
    v[537] = 0.5  # one frame's jump
    bt, bv = plots.upper_envelope(t, v, 0.2)
    k = int(np.argmax(bv))
    assert len(bt) == 50 and bv.max() == 0.5 and bt[k] <= t[537] < bt[k] + 0.2 + 1e-9
    assert np.all(np.diff(bt) > 0.19) and np.all(np.diff(bt) < 0.21)  # bins of 0.2 s
    ends = [*bt[1:], np.inf]
    for i, start in enumerate(bt):
        assert bv[i] == v[(t >= start) & (t < ends[i])].max()
    assert plots.upper_envelope(t, v, 0.0)[1] is v  # no binning asked


def test_the_inset_goes_inside_a_loop_and_away_from_a_line():
    a = np.linspace(0, 2 * np.pi, 400)
    loop = np.c_[0.5 + 0.45 * np.cos(a), 0.5 + 0.45 * np.sin(a)]
    assert plots._emptiest(loop)[:2] == (0.32, 0.32)  # the centre
    line = np.c_[np.linspace(0, 1, 400), np.full(400, 0.5)]
    x0, y0, w, h = plots._emptiest(line)
    assert not (y0 < 0.5 < y0 + h)


def test_a_wide_spread_gets_a_log_or_symlog_axis():
    fig, axes = plots.figure(1, 3)
    plots.auto_scale(axes[0, 0], np.array([0.3, 1.0, 80.0]))
    plots.auto_scale(axes[0, 1], np.array([0.0, 2.0, 300.0]))
    plots.auto_scale(axes[0, 2], np.array([1.0, 2.0, 3.0]))
    assert [ax.get_yscale() for ax in axes[0]] == ["log", "symlog", "linear"]
    assert axes[0, 1].get_ylim()[0] == 0  # nothing below zero to show
    plt.close(fig)
