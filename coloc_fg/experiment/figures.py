"""Figures of a run: top-down views like the paper's (matplotlib, imported when drawn)."""

from __future__ import annotations

import io

from ..session import SessionResult
from ..sim import Scenario


def trajectory_figure(scenario: Scenario, title: str, sessions: dict[str, list[SessionResult]]
                      ) -> bytes:
    """PNG of a top-down view of one run, a panel per strategy: the truth, each user's
    displayed eye and the corrections."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_users = len(scenario.users)
    strategies = list(sessions)
    fig, axes = plt.subplots(1, len(strategies), figsize=(4.2 * len(strategies), 4.4),
                             squeeze=False)
    for ax, name in zip(axes[0], strategies, strict=True):
        for i in range(n_users):
            user = scenario.users[i]
            res = sessions[name][i]
            act = res.active
            truth = user.truth.world_T_eye.positions[act]
            shown = res.displayed.positions[act]
            ax.plot(truth[:, 0], truth[:, 1], color="0.6", lw=2.5,
                    label="ground truth" if i == 0 else None)
            ax.plot(shown[:, 0], shown[:, 1], lw=0.8, color=f"C{i}",
                    label=f"{user.name} displayed")
            k = [e.frame for e in res.corrections()]
            if k:
                ax.plot(res.displayed.positions[k, 0], res.displayed.positions[k, 1], "x",
                        color="k", ms=4, label="corrections" if i == 0 else None)
        ax.set_title(f"{title}: {name}")
        ax.set_aspect("equal")
        ax.set_xlim(-3.5, 3.5)
        ax.set_ylim(-3.5, 3.5)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
