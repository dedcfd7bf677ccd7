"""A strategy: re-align every ``period_s``, whatever the residual (periodic re-alignment, a
common ad-hoc alternative to the paper's threshold), on the first measurement that arrives
once the period is over (never on a stale one)."""

from dataclasses import dataclass

from coloc_fg.strategies import Frame, OriginUpdate, Strategy


class Periodic(Strategy):
    name = "periodic"

    @dataclass(frozen=True)
    class Params:
        period_s: float = 5.0  #: time between re-alignments [s]
        level: bool = True

        def __post_init__(self) -> None:
            if not self.period_s > 0:
                raise ValueError(f"period_s must be > 0, got {self.period_s}")

    def start(self, frame: Frame):
        self.last_t = frame.t
        return self.align(frame)

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        if frame.t - self.last_t < self.params.period_s or len(frame.new_samples) == 0:
            return OriginUpdate(world_T_track)
        self.last_t = frame.t
        return OriginUpdate(self.align(frame), corrected=True, reason="period elapsed")
