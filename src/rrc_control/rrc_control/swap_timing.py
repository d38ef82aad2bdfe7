"""When a runtime controller swap happens (CONVENTIONS.md, "Controllers and switching"): at a
control instant, never moved. Plain integer arithmetic on nanosecond stamps."""

from __future__ import annotations

__all__ = ["PAST_SWAP_RULE", "swap_instant", "swap_has_passed"]

# A swap asked for a sim time that has already passed (the request arrived after the control
# instant it names had been stepped): refused, never moved to a later instant. A late request
# then changes nothing, whatever the host's speed made "late"; moving it would make the run's
# swap instant, and so its numbers, depend on when a message happened to arrive.
PAST_SWAP_RULE = (
    "a request whose at_s names a control instant the plant has already passed is refused "
    "(nothing changes; the answer says so); it is never moved to a later instant"
)


def swap_instant(at_ns: int, hc_ns: int) -> int:
    """The control instant (ns) a swap asked for at_ns happens at: the first multiple of hc at or
    after it."""
    return -(-at_ns // hc_ns) * hc_ns


def swap_has_passed(at_ns: int, checked_ns: int, hc_ns: int) -> bool:
    """True if the instant of a swap asked for at_ns is at or before checked_ns, the last control
    instant at which the plant looked for due swaps (-1 before the run): PAST_SWAP_RULE refuses it.
    """
    return swap_instant(at_ns, hc_ns) <= checked_ns
