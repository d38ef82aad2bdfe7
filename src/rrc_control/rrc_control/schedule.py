"""The control schedule on the plant's tick grid: which tick is a control instant, when a command
is due, and the order of the work within a tick. The headless runner (rrc_sim.closed_loop)
and the plant node's two pacers (lockstep and real time) step the same schedule.

Within tick k (time k tick_s):
  1. at a control instant (every hc_s): a due controller swap happens, then the state and the
     tool pose go out, the desired joint angles of the instant are checked against the limits
     and the motion law computes its output from this instant's measurement;
  2. where a command is due (every hc_s, or every tick with the 1 kHz loop) it is taken
     (lockstep: waited for), else the DAC holds the last one;
  3. the 1 kHz model-following loop (if the scheme has one) turns the newest Td and this tick's
     Ts into Tc;
  4. the plant advances one tick with that command held (DAC + zero-order hold).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .schemes import Scheme

__all__ = ["TickSchedule", "whole_ticks"]

NS = 1_000_000_000


def whole_ticks(period_s: float, tick_s: float, name: str = "hc_s") -> int:
    """period_s as a whole number of ticks (>= 1); ValueError naming `name` otherwise."""
    ticks = period_s / tick_s
    if not (ticks >= 1 - 1e-9) or abs(ticks - round(ticks)) > 1e-9 * max(1.0, ticks):
        raise ValueError(
            f"{name} = {period_s:g} s must be a whole number of plant ticks (tick_s = {tick_s:g} "
            f"s)"
        )
    return int(round(ticks))


@dataclass(frozen=True)
class TickSchedule:
    """tick_s, hc_s (s); command_every_tick: True with the 1 kHz loop (a command due each tick)."""

    tick_s: float
    hc_s: float
    command_every_tick: bool = False
    # derived once (they are read every tick by the runners): ticks per hc and per command
    hc_ticks: int = field(init=False, repr=False, compare=False)
    command_ticks: int = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        hc_ticks = whole_ticks(self.hc_s, self.tick_s)
        object.__setattr__(self, "hc_ticks", hc_ticks)
        object.__setattr__(self, "command_ticks", 1 if self.command_every_tick else hc_ticks)

    @classmethod
    def of(cls, scheme: Scheme, hc_s: float, tick_s: float = 1e-3) -> "TickSchedule":
        return cls(tick_s, hc_s, scheme.command_every_tick)

    @property
    def command_period_s(self) -> float:
        return self.command_ticks * self.tick_s

    def control_instant(self, k: int) -> bool:
        return k % self.hc_ticks == 0

    def command_due(self, k: int) -> bool:
        return k % self.command_ticks == 0

    def ticks(self, duration_s: float) -> int:
        """Ticks in duration_s (s)."""
        return int(round(duration_s / self.tick_s))
