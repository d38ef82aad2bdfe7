"""The one way every node's executable starts and stops (CONVENTIONS.md): rclpy.init, then
try/finally try_shutdown, Ctrl-C and external shutdown taken quietly, bad parameters (a value
refused by the node's table, a name it does not take, a parameter file rcl cannot parse)
reported in one line on stderr (exit 2) instead of a traceback."""

from __future__ import annotations

import atexit
import ctypes
import faulthandler
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import NoReturn

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from . import realtime
from .ros_parameters import refuse_unknown

__all__ = [
    "SHUTDOWN_SIGNALS",
    "SIGNALLED",
    "shutdown_on_signals",
    "run_node",
    "end_process",
    "graph_subscribers",
    "EXECUTORS",
    "EXECUTOR_ENV",
    "SPIN_TIMEOUT_S",
    "executor_kind",
    "make_executor",
    "spin",
    "QuietCollector",
    "FASTDDS_PROFILE",
    "FASTDDS_PROFILE_ENV",
    "use_graph_profile",
]

# Hang guards of a node's start and of a refused node's exit (wall time, never an outcome): a hung
# rclpy.init or node construction (normally 1-3 s) dumps every thread's stack into the node's log
# and exits 1; a refused node's middleware teardown that has not ended after REFUSED_EXIT_GUARD_S
# is abandoned (stacks dumped), and the node still exits 2 with its one line said. Seen twice in
# ~15 suite runs: an arm_sim_node refusing an unknown parameter never exited (180 s).
# Where (issue 22): that exit was sys.exit with the node still alive (never destroyed). exit()'s
# handlers then run Fast DDS's static DomainParticipantFactory destructor, which deletes the live
# participant (~DomainParticipantImpl -> ~DataWriterImpl -> RTPSParticipantImpl::
# deleteUserEndpoint, waiting on the participant's endpoint lock) while its receive threads still
# run discovery for the other participants of the domain (EDP pairing a remote reader with that
# same writer: StatefulWriter::matched_reader_add). That race crashed 5 of ~990 such exits here
# (SIGSEGV in matched_reader_add, core dumps), beside a graph that publishes and calls the node's
# services. The hang is most likely the same race ending on a lock instead of on freed memory
# (no hang was seen here). rclpy's try_shutdown does not delete the participant, and it ended
# within 0.25 s in every run here. os._exit below skips exit()'s handlers, so a refused node
# never runs that destructor; the join is only a guard.
STARTUP_GUARD_S = 120.0
REFUSED_EXIT_GUARD_S = 10.0

# The graph's Fast DDS participant profile (fastdds_localhost.xml: why, and what it changes)
FASTDDS_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fastdds_localhost.xml")
FASTDDS_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def use_graph_profile() -> None:
    """The graph's Fast DDS profile for this process (before rclpy.init; its children inherit
    it), unless the user has named a profile file of their own."""
    os.environ.setdefault(FASTDDS_PROFILE_ENV, FASTDDS_PROFILE)


SHUTDOWN_SIGNALS = (signal.SIGINT, signal.SIGTERM)
SIGNALLED = threading.Event()  # set once a shutdown signal has arrived


def shutdown_on_signals() -> None:
    """SIGINT and SIGTERM shut the default context down from a thread of ours (sigwait), not
    through rclpy's signal handler; every spin here has a timeout and checks the context.

    Why: rclpy 7.1's handler now and then takes a SIGTERM without shutting the context down
    (seen here under load: 4 of 80 controller nodes terminated at random instants kept spinning,
    SIGTERM caught, none pending; the suite's SIGTERM-then-wait steps hung on them). Call before
    rclpy.init: blocked in this thread, the signals stay blocked in every thread the middleware
    creates, so only the sigwait below receives them."""
    signal.pthread_sigmask(signal.SIG_BLOCK, SHUTDOWN_SIGNALS)

    def wait() -> None:
        signal.sigwait(SHUTDOWN_SIGNALS)
        SIGNALLED.set()
        rclpy.try_shutdown()

    threading.Thread(target=wait, name="shutdown-on-signal", daemon=True).start()


def run_node(
    make_node: Callable, body: Callable | None = None, argv=None, own_signals: bool = False
) -> NoReturn:
    """Build the node with make_node(); run body(node) -> exit code, or spin until shut down;
    then end the process with that code (`end_process`; an exception propagates as before).
    SIGINT/SIGTERM at any moment end it with exit code 130 (`shutdown_on_signals`), unless the
    body handles them itself (`own_signals`: the recorder drains and closes its bag first)."""
    end_process(_run_node(make_node, body, argv, own_signals))


def _run_node(make_node: Callable, body: Callable | None, argv, own_signals: bool) -> int:
    # before rclpy.init: the middleware's threads, created by it, inherit the policy, the lock
    # and the blocked signals
    realtime.apply_from_environment()
    use_graph_profile()
    if not own_signals:
        shutdown_on_signals()
    faulthandler.dump_traceback_later(STARTUP_GUARD_S, exit=True)
    try:
        rclpy.init(
            args=argv if argv is not None else sys.argv,
            signal_handler_options=SignalHandlerOptions.ALL
            if own_signals
            else SignalHandlerOptions.NO,
        )
    except RuntimeError as exc:  # rclpy's RCLError: e.g. a --params-file rcl cannot parse
        faulthandler.cancel_dump_traceback_later()
        print(f"error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    try:
        try:
            node = make_node()
            refuse_unknown(node)
        except (ValueError, TypeError, InvalidParameterTypeException) as exc:
            # every refusal names its node (ParameterError: node, parameter, value, allowed)
            print(f"error: {exc}", file=sys.stderr)
            _leave_refused(2)
        faulthandler.cancel_dump_traceback_later()
        code = body(node) if body is not None else spin(node) or 0
        return 130 if SIGNALLED.is_set() else code
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    except Exception:
        if not rclpy.ok():  # a signal shut the context down under a call in progress
            return 130
        raise
    finally:
        faulthandler.cancel_dump_traceback_later()  # a start that ended by a signal or an error
        rclpy.try_shutdown()


def end_process(code: int) -> None:
    """End a node's process once its node is shut down, as the refused one does: Python's exit
    handlers run and every stdio buffer is flushed, then os._exit. Why not the interpreter's
    exit: exit()'s C++ static destructors race the middleware's receive threads (see
    STARTUP_GUARD_S: 5 SIGSEGV in ~990 exits), and its module teardown costs the plant 0.2-0.6 s
    of CPU, every graph run. Nothing is left to save: summaries and bags are closed by then."""
    faulthandler.cancel_dump_traceback_later()
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)  # C stdio (rcutils' console output)
    os._exit(0 if code is None else code if isinstance(code, int) else 1)


def _leave_refused(code: int) -> None:
    """A node refused at start has said its one line: shut rclpy down within
    REFUSED_EXIT_GUARD_S and exit `code` without the interpreter's teardown (the node never ran;
    nothing is left to save), whatever the middleware does."""
    faulthandler.cancel_dump_traceback_later()
    sys.stdout.flush()
    sys.stderr.flush()
    teardown = threading.Thread(target=rclpy.try_shutdown, name="refused-teardown", daemon=True)
    teardown.start()
    teardown.join(REFUSED_EXIT_GUARD_S)
    if teardown.is_alive():
        print(
            f"(hang guard: rclpy shutdown had not ended {REFUSED_EXIT_GUARD_S:g} s after the "
            f"refusal; its threads' stacks follow, exiting {code} anyway)",
            file=sys.stderr,
        )
        faulthandler.dump_traceback(all_threads=True)
    sys.stderr.flush()
    os._exit(code)


# the nodes that only watch the graph: a recorder, and a Foxglove server (rrc_bringup.ros_foxglove,
# or foxglove_bridge) reading a topic because a viewer subscribed to it
WATCHERS = ("recorder", "foxglove_server", "foxglove_bridge")


def graph_subscribers(node, topic: str, ignore: tuple[str, ...] = WATCHERS) -> int:
    """Subscriptions to `topic` from nodes of the graph, not counting a recorder or a Foxglove
    server: a node that waits for its consumers must not take one of those for one."""
    return sum(
        1 for info in node.get_subscriptions_info_by_topic(topic) if info.node_name not in ignore
    )


# The executor every node spins (a process-wide choice, like a component container's): rclpy's
# EventsExecutor (C++, events queued by the middleware's listeners) or the default
# SingleThreadedExecutor, which rebuilds its wait set in Python on every spin (~100-200 us here).
EXECUTORS = ("events", "single")
EXECUTOR_ENV = "RRCSIM_EXECUTOR"
# EventsExecutor.spin_once() without a timeout never fires a timer (rclpy 7.1: seen here, a
# 50 ms timer fired 0 times in 1 s; 20 times with a timeout), so every spin here has one
SPIN_TIMEOUT_S = 0.1


def executor_kind() -> str:
    kind = os.environ.get(EXECUTOR_ENV, "events") or "events"
    if kind not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={kind!r}: choose one of {', '.join(EXECUTORS)}")
    return kind


def make_executor(context=None):
    context = context or rclpy.get_default_context()
    if executor_kind() == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(node, executor=None) -> None:
    """rclpy.spin on the process's executor (make_executor), always with a timeout (timers);
    the garbage collector is frozen once the node is built (start-up's objects are never
    scanned again) and runs only its young generation, once per second, between callbacks."""
    executor = executor or make_executor(node.context)
    executor.add_node(node)
    collector = QuietCollector()
    try:
        while executor.context.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
            collector.maybe_collect()
    finally:
        collector.restore()
        executor.remove_node(node)


class QuietCollector:
    """No automatic garbage collection inside a loop: gc.freeze() after start-up, automatic
    collection off, and the young generation collected at most once per `period_s`, when the
    loop calls maybe_collect() at a moment of its choosing (cyclic garbage, rare here, is still
    freed). RRCSIM_GC=auto keeps Python's automatic collector."""

    def __init__(self, period_s: float = 1.0):
        import time

        self._clock = time.monotonic
        self.period_s = period_s
        self.enabled = os.environ.get("RRCSIM_GC", "quiet") != "auto"
        self._next = self._clock() + period_s
        if self.enabled:
            gc.collect()
            gc.freeze()
            gc.disable()

    def maybe_collect(self) -> None:
        if self.enabled and self._clock() >= self._next:
            gc.collect(0)
            self._next = self._clock() + self.period_s

    def restore(self) -> None:
        if self.enabled:
            gc.enable()
