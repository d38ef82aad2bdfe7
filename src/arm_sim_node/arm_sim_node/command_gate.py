"""What the plant takes at its boundary (the hardware never trusts a stale command): commands and
desired joint angles, admitted or refused with a reason that is counted and kept. No rclpy: the
node decodes the messages and hands the values here.

Lockstep: only the command stamped with the instant due is taken (one stamped before it, or
after the plant's present, is refused); real time: the newest command wins, one ahead of the
plant, older than the one held, or older than the watchdog is refused. Desired joint angles:
stamped after the last instant checked and at most one control instant ahead of the plant's
present (the trajectory publishes each instant's angles one control period early, so they are in
before the plant and the controller reach it).
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHECKED_KEPT", "CommandGate"]

# checked desired angles remembered: a re-sent copy of one of them is no refusal
CHECKED_KEPT = 8


class CommandGate:
    """mode: lockstep or realtime; watchdog_s (s): real time's oldest command kept."""

    def __init__(self, mode: str, watchdog_s: float):
        self.mode, self.watchdog_ns = mode, int(watchdog_s * 1e9)
        self.watchdog_s = watchdog_s
        self.pending: dict[int, np.ndarray] = {}  # lockstep: commands by stamp (ns)
        self.due_ns: int | None = None  # lockstep: the stamp the plant waits for
        self.last_used_ns = -1  # stamp of the command in the DAC
        self.held: np.ndarray | None = None  # real time: the command in the DAC
        self.targets: dict[
            int, np.ndarray
        ] = {}  # lockstep: desired angles by stamp, checked when due
        self.last_target_ns = -1
        self.checked: dict[int, np.ndarray] = {}  # the desired angles last checked, by stamp
        self.closed: str | None = None  # why nothing is taken now (a swap in progress)
        self.rejected = 0
        self.rejections: list[str] = []

    def refuse(self, why: str) -> str:
        self.rejected += 1
        self.rejections.append(why)
        return why

    def command(
        self,
        topic: str,
        wanted_topic: str,
        loop: str,
        stamp: int,
        now: int,
        cmd: np.ndarray | None,
        decode_error: str | None = None,
    ) -> tuple[bool, str | None]:
        """(taken, refusal) for a command on `topic` stamped `stamp` (ns) with the plant at `now`
        (ns) and the drives taking `wanted_topic` (`loop`: the analog loop's name)."""
        if self.closed is not None:
            return False, self.refuse(
                f"command refused: {self.closed} (stamp {stamp / 1e9:.6f} s)"
            )
        if topic != wanted_topic:
            return False, self.refuse(
                f"command refused: {topic} while the drives take {wanted_topic} ({loop} loop)"
            )
        if decode_error is not None:
            return False, self.refuse(f"command refused: {decode_error}")
        if self.mode == "realtime":
            return self._newest(stamp, now, cmd)
        if stamp > now:
            return False, self.refuse(
                f"command refused: stamp {stamp / 1e9:.6f} s is in the future (plant at "
                f"{now / 1e9:.6f} s)"
            )
        if self.due_ns is not None and stamp < self.due_ns or stamp <= self.last_used_ns:
            return False, self.refuse(
                f"command refused: stamp {stamp / 1e9:.6f} s is in the past (due {now / 1e9:.6f} "
                f"s)"
            )
        self.pending[stamp] = cmd
        return True, None

    def _newest(self, stamp: int, now: int, cmd: np.ndarray) -> tuple[bool, str | None]:
        if stamp == self.last_used_ns:
            return False, None  # the held command re-sent (its state was): nothing new
        if stamp > now:
            return False, self.refuse(
                f"command refused: stamp {stamp / 1e9:.6f} s is in the future (plant at "
                f"{now / 1e9:.6f} s)"
            )
        if stamp < self.last_used_ns:
            return False, self.refuse(
                f"command refused: stamp {stamp / 1e9:.6f} s is older than the command held"
            )
        if now - stamp > self.watchdog_ns:
            return False, self.refuse(
                f"command refused: stamp {stamp / 1e9:.6f} s is older than the watchdog "
                f"({self.watchdog_s:g} s)"
            )
        self.held, self.last_used_ns = cmd, stamp
        return True, None

    def take(self, due: int) -> np.ndarray:
        """Lockstep: the command stamped `due`, now in the DAC (the others dropped)."""
        cmd = self.pending.pop(due)
        self.due_ns, self.last_used_ns = None, due
        self.pending.clear()
        return cmd

    def new_law(self, now: int) -> None:
        """A swap changed the loop at `now` (ns): only the new law's answers from now on."""
        self.pending.clear()
        self.last_used_ns = now - 1

    def desired(
        self, stamp: int, now: int, ahead_ns: int, q_d: np.ndarray | None = None
    ) -> tuple[bool, str | None]:
        """(new, refusal) for desired joint angles `q_d` (rad) stamped `stamp` (ns), plant at `now`
        (ns), taken up to `ahead_ns` (ns, one control period) ahead: new is False for the angles
        of an instant already checked, re-sent (the trajectory re-sends its points when the plant
        re-sends a state it waits on; such a copy can arrive after the plant moved on)."""
        if stamp > now + ahead_ns:
            return False, self.refuse(
                f"desired joint angles refused: stamp {stamp / 1e9:.6f} s is in the future "
                f"(plant at {now / 1e9:.6f} s, angles taken up to {ahead_ns / 1e9:g} s ahead)"
            )
        if stamp < self.last_target_ns:
            checked = self.checked.get(stamp)
            if checked is not None and q_d is not None and np.array_equal(checked, q_d):
                return False, None
            return False, self.refuse(
                f"desired joint angles refused: stamp {stamp / 1e9:.6f} s is in the past "
                f"(checked up to {self.last_target_ns / 1e9:.6f} s)"
            )
        return stamp != self.last_target_ns, None

    def target_checked(self, due: int) -> np.ndarray:
        """Lockstep: the desired angles stamped `due`, now checked (older ones dropped)."""
        q_d = self.targets[due]
        self.taken_target(due, q_d)
        self.targets = {s: q for s, q in self.targets.items() if s > due}
        return q_d

    def taken_target(self, stamp: int, q_d: np.ndarray) -> None:
        """The desired angles stamped `stamp` are checked (the last CHECKED_KEPT are kept, so a
        late copy of them is known for one)."""
        self.last_target_ns = stamp
        self.checked[stamp] = q_d
        while len(self.checked) > CHECKED_KEPT:
            self.checked.pop(next(iter(self.checked)))
