"""How the metrics are shown, in the tables and the figures alike: a title, the unit they are
shown in, the factor from the SI value to it, and the format of a table's number."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Shown:
    metric: str
    title: str
    scale: float  #: SI value x scale = the value in ``unit``
    unit: str
    fmt: str  #: of a table's number

    @property
    def heading(self) -> str:
        return f"{self.title} [{self.unit}]"


SHOWN = (
    Shown("ate_rmse_paper", "ATE RMSE vs the reference as received (the paper's measure)", 100,
          "cm", "{:.2f}"),
    Shown("ate_rmse", "ATE RMSE vs ground truth (co-location error)", 100, "cm", "{:.2f}"),
    Shown("jumps", "visible jumps (per-frame steps above threshold)", 1, "count", "{:.0f}"),
    Shown("max_step_translation", "largest per-frame correction step", 100, "cm", "{:.1f}"),
    Shown("display_latency", "displayed pose behind the true head", 1, "ms", "{:.1f}"),
    Shown("jitter", "jitter above the cutoff", 1000, "mm", "{:.2f}"),
    Shown("fistbump_hand_error", "fist-bump hand-to-hand vector error", 100, "cm", "{:.2f}"),
    Shown("remote_head_error", "head-to-head vector error, as seen", 100, "cm", "{:.2f}"),
    Shown("remote_hand_error", "head-to-hands vector error, as seen", 100, "cm", "{:.2f}"),
    Shown("remote_jitter", "remote head's jitter above the cutoff, as seen", 1000, "mm",
          "{:.2f}"),
    Shown("remote_delay", "remote head behind the one its user sees", 1, "ms", "{:.1f}"),
)
#: the multi-user figures also given per rendering method (``<metric>@<method>``)
PER_METHOD = ("remote_head_error", "remote_hand_error", "remote_jitter", "remote_delay")
