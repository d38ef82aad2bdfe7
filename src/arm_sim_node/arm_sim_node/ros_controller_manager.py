"""The controller manager beside the simulated hardware (the role of ros2_control's): the service
`/arm_sim_node/switch_controller`, the lifecycle calls of a swap (ControllerSwitch), and when a
swap happens within the plant's tick schedule (ControllerManager). The manager talks to the
plant node through a narrow interface (`Hardware`): the plant's time, taking a new analog loop,
reporting; it never touches the node's other state.

The service is a plain callback on a node of its own (`<plant>_switch_service`), spun by a
thread of its own: the plant's executor (the EventsExecutor, which runs no coroutine) never sees
it. The callback queues the request and blocks its worker thread of that executor until the
plant has done or refused the swap; the lifecycle calls run in the switch's worker thread.

Service type rcl_interfaces/srv/SetParameters (the standard interfaces have no "switch to X"
service; this one carries named values and answers successful + reason): request parameters
`controller` (string: pd, ect, ctcmf, ctdmf, or a registered user controller's node name) and
optionally `at_s` (double: swap at the first
control instant at or after this sim time, s; default the next one), read or refused by
name by `swap_request`. The answer comes when the
swap is done or refused. A request whose at_s has passed when it arrives is refused at once
(rrc_control.swap_timing.PAST_SWAP_RULE). Strict (CONVENTIONS.md): the new scheme's nodes are
configured if
needed and activated only after the old ones are deactivated; if any step fails the old nodes
are re-activated, the plant keeps its loop, and the reason is returned.

The same manager speaks ros2_control's service interface (`/controller_manager/list_controllers`,
`switch_controller`, ...: ros_cm_services), whose switch is a translation onto swap_and_wait.
`rrcsim swap` asks a swap at the next control instant there; this service stays for a swap at a
given instant (`at_s`: `rrcsim swap --at`, `--plan`), which SwitchController cannot carry.

A swap names a controller of the manager's table (controller_table): a scheme, or a user's
lifecycle node registered with the interface it commands (parameter `user_controllers`). The
manager drives every one through its standard lifecycle services; a node that is in the graph
but serves none (not a lifecycle node) is refused by name: it could be neither activated nor
deactivated, so it could never take turns with the others.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import State as LcState
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.task import Future

from rrc_control.schemes import LIFECYCLE_NODES
from rrc_control.swap_timing import PAST_SWAP_RULE, swap_has_passed
from rrc_ros.messages import sim_ns
from rrc_ros.ros_qos import STATE_QOS
from rrc_ros.ros_services import RESEND_S, call_resending
from rrc_ros.summary import ERROR_LEVEL, SWAP_DONE, SWAP_REFUSED, level_of

from .controller_table import ControllerTable
from .ros_cm_services import ControllerManagerServices
from .swap_request import SwapRequestError, read_swap_request

__all__ = [
    "CALL_TIMEOUT_S",
    "DISCOVERY_GRACE_S",
    "REASON_WAIT_S",
    "SwapError",
    "SwapRequest",
    "ControllerSwitch",
    "Hardware",
    "ControllerManager",
]

CALL_TIMEOUT_S = (
    5.0  # real time: longest wait for a lifecycle service (lockstep: the plant's hang guard)
)
# longest wait for a swap's node to appear in the graph (participants announce every 0.25 s,
# rrc_ros/fastdds_localhost.xml; a node is seen within ~1 s of its start): then it is refused
DISCOVERY_GRACE_S = 5.0
# a node in the graph that lists services but not the lifecycle ones for this long (wall s) is
# no lifecycle node: a node's endpoints are announced together and come within ms of another
# near idle; 3 s leaves a loaded host's discovery room, so a lifecycle node is never refused
NOT_LIFECYCLE_AFTER_S = 3.0
LIFECYCLE_SERVICES = {
    "get_state": "lifecycle_msgs/srv/GetState",
    "change_state": "lifecycle_msgs/srv/ChangeState",
}
REASON_WAIT_S = 10.0  # longest wait for the diagnostic that says why a node refused a transition


class SwapError(RuntimeError):
    """A swap step that failed; the message says which node and why."""


@dataclass(order=True)
class SwapRequest:
    at_ns: int
    seq: int
    target: str = field(compare=False)
    done: Future = field(compare=False)


class ControllerSwitch:
    """Owned by the plant node; `due(t_ns)` pops the requests to execute at a control instant;
    `start(target)` runs the lifecycle calls in a worker thread on a node of its own (the plant
    keeps ticking in real time), `result()` is None until they are done."""

    def __init__(
        self, node, active: str, hc_s: float, refuse_past, table: ControllerTable | None = None
    ):
        # (target, at_s) -> (False, reason): answers a request for a passed instant
        self.refuse_past = refuse_past
        self.table = table or ControllerTable()
        self.node = rclpy.create_node(f"{node.get_name()}_switch", context=node.context)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(self.node)
        self._worker: threading.Thread | None = None
        self._outcome: tuple[bool, str] | None = None
        self.active = active
        self.queue: list[SwapRequest] = []
        self._seq = 0
        self._clients: dict[str, tuple] = {}
        self.last_error: dict[str, str] = {}
        self.call_timeout_s = CALL_TIMEOUT_S
        self.checked_ns = -1  # the last control instant at which the plant looked for due swaps
        self.hc_ns = int(round(hc_s * 1e9))
        # the queue and checked_ns are shared by the plant's thread and the service's threads
        self._lock = threading.Lock()
        # the service on its own node and thread: each waiting request holds one of the
        # executor's threads (reentrant group), so several can wait at once, as `rrcsim swap
        # --plan` asks; the plant's own executor never runs it
        self.service_node = rclpy.create_node(
            f"{node.get_name()}_switch_service",
            context=node.context,
            start_parameter_services=False,
        )
        self.service_executor = MultiThreadedExecutor(num_threads=4, context=node.context)
        self.service_executor.add_node(self.service_node)
        self.service_node.create_service(
            SetParameters,
            node.get_fully_qualified_name().rstrip("/") + "/switch_controller",
            self._on_request,
            callback_group=ReentrantCallbackGroup(),
        )
        self._serving = True
        self._service_thread = threading.Thread(
            target=self._serve, name="switch-service", daemon=True
        )
        self._service_thread.start()
        self.node.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, STATE_QOS
        )
        for name in self.table.nodes:
            self._client(name)  # discovered now, so a swap makes no first-call discovery wait

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name in LIFECYCLE_NODES and level_of(s) >= ERROR_LEVEL:
                self.last_error[s.name] = s.message

    def _serve(self) -> None:
        while self._serving and self.service_node.context.ok():
            self.service_executor.spin_once(timeout_sec=0.1)

    def _on_request(self, request, response):
        try:
            target, at_s = read_swap_request(request.parameters, self.table.names)
        except SwapRequestError as exc:
            response.results = [SetParametersResult(successful=False, reason=str(exc))]
            return response
        ok, reason = self.swap_and_wait(target, at_s)
        response.results = [SetParametersResult(successful=ok, reason=reason)]
        return response

    def swap_and_wait(self, target: str, at_s: float) -> tuple[bool, str]:
        """Queue a swap to `target` at at_s (NEXT_INSTANT: the next control instant) and block
        this (a service's) thread until the plant has done or refused it: (ok, reason). Every
        service's swap comes through here (this one's and ros_cm_services')."""
        with (
            self._lock
        ):  # the check and the queueing at once: the plant cannot pass at_s in between
            passed = at_s >= 0 and swap_has_passed(
                int(round(at_s * 1e9)), self.checked_ns, self.hc_ns
            )
            done = None if passed else self._enqueue(target, at_s)
        if done is None:
            return self.refuse_past(target, at_s)
        answered = threading.Event()
        done.add_done_callback(lambda _f: answered.set())
        while not answered.wait(0.5):
            if not self.service_node.context.ok():
                break
        return done.result() if done.done() else (False, "the plant shut down before the swap")

    def request(self, target: str, at_s: float) -> Future:
        """Queue a swap to `target` at the first control instant at or after at_s (s); the
        future gets (ok, reason) when it is done or refused."""
        self.table.get(target)
        with self._lock:
            return self._enqueue(target, at_s)

    def _enqueue(self, target: str, at_s: float) -> Future:
        done = Future()
        self._seq += 1
        self.queue.append(SwapRequest(int(round(at_s * 1e9)), self._seq, target, done))
        self.queue.sort()
        return done

    def due(self, t_ns: int) -> list[SwapRequest]:
        with self._lock:
            out = [r for r in self.queue if r.at_ns <= t_ns]
            self.queue = [r for r in self.queue if r.at_ns > t_ns]
        return out

    def look(self, t_ns: int) -> bool:
        """At a control instant: mark it looked at; is a queued swap due?"""
        with self._lock:
            self.checked_ns = max(self.checked_ns, t_ns)
            return bool(self.queue) and self.queue[0].at_ns <= t_ns

    def pop_due(self, t_ns: int) -> SwapRequest | None:
        with self._lock:
            return self.queue.pop(0) if self.queue and self.queue[0].at_ns <= t_ns else None

    # ------------------------------------------------------------- lifecycle calls
    def _client(self, name: str):
        if name not in self._clients:
            self._clients[name] = (
                self.node.create_client(GetState, f"/{name}/get_state"),
                self.node.create_client(ChangeState, f"/{name}/change_state"),
            )
        return self._clients[name]

    def _call(self, client, request, resend_s: float):
        if not client.wait_for_service(timeout_sec=self.call_timeout_s):
            raise SwapError(
                f"no service {client.srv_name} after {self.call_timeout_s:g} s: is that node up?"
            )
        answer = call_resending(
            client,
            request,
            lambda future, s: self.executor.spin_until_future_complete(future, timeout_sec=s),
            self.call_timeout_s,
            resend_s,
        )
        if answer is None:
            raise SwapError(f"{client.srv_name} did not answer in {self.call_timeout_s:g} s")
        return answer

    def state(self, name: str) -> int:
        """The node's lifecycle state (get_state is idempotent: sent again until answered, a lost
        reply, rrc_ros.ros_services; every swap step asks it before changing a node's state)."""
        return self._call(self._client(name)[0], GetState.Request(), RESEND_S).current_state.id

    def transition(self, name: str, transition: int, label: str) -> None:
        self.last_error.pop(name, None)
        ok = self._call(
            self._client(name)[1],
            ChangeState.Request(transition=Transition(id=transition)),
            math.inf,  # sent once: a transition is not idempotent
        ).success
        if not ok:
            if name not in LIFECYCLE_NODES:  # a user's node: it says why in its own log
                raise SwapError(
                    f"{name} refused to {label} (its lifecycle callback failed; see its log)"
                )
            # its diagnostic with the reason (sent before its answer, but on another topic)
            end = time.monotonic() + REASON_WAIT_S
            while name not in self.last_error and time.monotonic() < end:
                self.executor.spin_once(timeout_sec=0.05)
            why = self.last_error.get(
                name, f"it gave no reason within {REASON_WAIT_S:g} s; see its log"
            )
            raise SwapError(f"{name} refused to {label}: {why}")

    def start(self, target: str) -> None:
        """Begin the swap to `target` in the worker thread."""
        self._outcome = None

        def work():
            try:
                self.execute(target)
                self._outcome = (True, "")
            except SwapError as exc:
                self._outcome = (False, str(exc))
            except Exception as exc:  # a broken call must not leave the plant waiting forever
                self._outcome = (False, f"{type(exc).__name__}: {exc}")

        self._worker = threading.Thread(target=work, name="controller-switch", daemon=True)
        self._worker.start()

    def result(self) -> tuple[bool, str] | None:
        """(ok, why) once the worker is done, else None."""
        if self._worker is not None and not self._worker.is_alive():
            self._worker = None
            return self._outcome
        return None

    @property
    def running(self) -> bool:
        return self._worker is not None and self._worker.is_alive()

    def destroy(self) -> None:
        self._serving = False
        self._service_thread.join(timeout=2.0)
        self.service_executor.shutdown()
        self.service_node.destroy_node()
        self.executor.shutdown()
        self.node.destroy_node()

    def _absent(self, names) -> list[str]:
        graph = set(self.node.get_fully_qualified_node_names())
        return [name for name in names if f"/{name}" not in graph]

    def _services_of(self, name: str) -> dict[str, list[str]] | None:
        """{service: types} the node `name` (root namespace) serves; None if it is not seen."""
        try:
            found = self.node.get_service_names_and_types_by_node(name, "/")
        except Exception:  # rclpy raises when the node is not (or no longer) in the graph
            return None
        return {service: list(types) for service, types in found}

    def lifecycle_missing(self, name: str) -> list[str]:
        """The standard lifecycle services node `name` does not serve (with their types)."""
        served = self._services_of(name) or {}
        return [
            f"/{name}/{srv} ({kind})"
            for srv, kind in LIFECYCLE_SERVICES.items()
            if kind not in served.get(f"/{name}/{srv}", [])
        ]

    def _not_lifecycle(self, names, target: str) -> None:
        """Refuse the swap if one of `names` (in the graph) is no lifecycle node: it lists
        services, none of them the lifecycle ones, for NOT_LIFECYCLE_AFTER_S (or lists none
        within DISCOVERY_GRACE_S)."""
        start = time.monotonic()
        since: dict[str, float] = {}
        while True:
            now = time.monotonic()
            lacking = {n: m for n in names if (m := self.lifecycle_missing(n))}
            if not lacking:
                return
            for n in lacking:
                if self._services_of(n):
                    since.setdefault(n, now)
            late = [
                n
                for n in lacking
                if now - since.get(n, math.inf) >= NOT_LIFECYCLE_AFTER_S
                or now - start >= DISCOVERY_GRACE_S
            ]
            if late:
                n = late[0]
                c = self.table.get(self.table.of_node(n))
                raise SwapError(
                    f"{n} is not a lifecycle node: it serves no {' and no '.join(lacking[n])}, "
                    f"so the controller manager can neither activate nor deactivate it (it would "
                    f"command the arm beside the active controller); write it as an "
                    f"rclpy.lifecycle.LifecycleNode (examples/lifecycle_velocity_pd.py), or run "
                    f"it alone: rrcsim bringup --controller none --interface {c.interface}"
                )
            time.sleep(0.05)

    def execute(self, target: str) -> None:
        """Configure (if needed) and activate the target's nodes, deactivating the active ones
        first; on any failure restore the old set and raise SwapError."""
        wanted = self.table.get(target)
        off, on = self.table.steps(self.active, target)
        # a node that is not in the graph is refused once discovery would have shown it (its
        # services would be waited for up to the hang guard); one that is there but still
        # starting is waited for
        end = time.monotonic() + DISCOVERY_GRACE_S
        while (missing := self._absent(on)) and time.monotonic() < end:
            time.sleep(0.05)
        if missing and wanted.user:
            raise SwapError(
                f"no node {missing[0]} in the graph within {DISCOVERY_GRACE_S:g} s ({target} is "
                f"your controller on {wanted.interface}'s interface, user_controllers): start it "
                f"first"
            )
        if missing:
            raise SwapError(
                f"no node {' or '.join(missing)} in the graph within {DISCOVERY_GRACE_S:g} s "
                f"({target} runs on {', '.join(on)}): start it first, e.g. with bring-up's "
                f"--standby {target}"
            )
        self._not_lifecycle(on, target)
        for (
            name
        ) in on:  # configure first: a controller with bad gains is refused before anything changes
            st = self.state(name)
            if st == LcState.PRIMARY_STATE_UNCONFIGURED:
                self.transition(name, Transition.TRANSITION_CONFIGURE, "configure")
            elif st not in (LcState.PRIMARY_STATE_INACTIVE, LcState.PRIMARY_STATE_ACTIVE):
                raise SwapError(f"{name} is in lifecycle state {st}, cannot be activated")
        deactivated, activated = [], []
        try:
            for name in off:
                if self.state(name) == LcState.PRIMARY_STATE_ACTIVE:
                    self.transition(name, Transition.TRANSITION_DEACTIVATE, "deactivate")
                    deactivated.append(name)
            for name in on:
                if self.state(name) != LcState.PRIMARY_STATE_ACTIVE:
                    self.transition(name, Transition.TRANSITION_ACTIVATE, "activate")
                    activated.append(name)
        except SwapError:
            for name in activated:
                self.transition(name, Transition.TRANSITION_DEACTIVATE, "deactivate")
            for name in deactivated:
                self.transition(name, Transition.TRANSITION_ACTIVATE, "re-activate")
            raise
        self.active = target


class Hardware(Protocol):
    """What the manager needs from the plant node."""

    @property
    def t_s(self) -> float: ...  # the plant's time (s)

    mode: str  # lockstep or realtime
    tick_s: float  # the plant's tick (s)

    def take_scheme(
        self, target: str
    ) -> np.ndarray: ...  # the plant's loop for `target`; the command the DAC holds

    def holding_command(self) -> np.ndarray: ...  # the command that holds the arm where it is

    def report(
        self, level: int, message: str, values: dict | None = None
    ) -> None: ...  # log + /diagnostics

    def spin_once(self, timeout_s: float) -> None: ...


class ControllerManager:
    """Swaps at control instants (the plant's tick schedule, rrc_control.schedule): lockstep does
    the whole swap at its instant (the plant waits); real time starts it at its instant, holds
    the last command for one period and then the holding command while the lifecycle calls run,
    and takes the new loop at the first control instant after they are done."""

    def __init__(
        self,
        hardware: Hardware,
        node,
        active: str,
        hc_s: float,
        call_timeout_s: float | None = None,
        table: ControllerTable | None = None,
    ):
        self.hw = hardware
        self.table = table or ControllerTable()
        self.switch = ControllerSwitch(node, active, hc_s, self._refuse_past, self.table)
        if call_timeout_s is not None:
            self.switch.call_timeout_s = call_timeout_s
        # ros2_control's services (/controller_manager/...), on the switch service's executor
        self.services = ControllerManagerServices(
            self.switch, hardware.mode, hc_s, hardware.tick_s, self.table
        )
        self.records: list[
            dict
        ] = []  # every swap done or refused, as `rrcsim bringup --json` lists them
        self.request_running: SwapRequest | None = None
        self.started_t_s = 0.0
        self._wall0, self._from = 0.0, active

    @property
    def active(self) -> str:
        return self.switch.active

    @property
    def active_nodes(self) -> tuple[str, ...]:
        """The nodes of the active controller (a scheme's, or the user's node)."""
        return self.table.get(self.switch.active).nodes

    @property
    def in_progress(self) -> bool:
        return self.request_running is not None

    def request(self, target: str, at_s: float) -> Future:
        return self.switch.request(target, at_s)

    def finish_requests(self) -> None:
        """Answer swap requests the run did not reach."""
        if not (self.switch.queue or self.request_running):
            return
        if self.request_running is not None:
            while self.switch.running:
                time.sleep(0.01)
            self._finish()
        for req in self.switch.due(2**62):
            req.done.set_result(
                (False, f"the run ended at t={self.hw.t_s:.3f} s before the swap to {req.target}")
            )
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            self.hw.spin_once(0.05)

    def destroy(self) -> None:
        self.switch.destroy()
        self.services.destroy()

    def _refuse_past(self, target: str, at_s: float) -> tuple[bool, str]:
        """PAST_SWAP_RULE: answer a request for an instant already passed, at once."""
        old = self.switch.active
        reason = (
            f"swap {old} -> {target} at t={at_s:.3f} s refused: that instant has passed (plant at "
            f"t={self.hw.t_s:.3f} s "
            f"when the request arrived; {PAST_SWAP_RULE}); {old} stays active"
        )
        self._answer(
            SwapRequest(int(round(at_s * 1e9)), 0, target, Future()),
            False,
            reason,
            self.hw.t_s,
            0.0,
            old,
        )
        return False, reason

    def due(self) -> bool:
        """At a control instant: is a queued swap due now? (Marks the instant as looked at.)"""
        return self.switch.look(sim_ns(self.hw.t_s))

    def start_due(self) -> bool:
        """At a control instant: begin the first due swap (its lifecycle calls run in the switch's
        worker). Returns True if one is now in progress; a request for the active scheme is
        answered at once."""
        while self.due():
            req = self.switch.pop_due(sim_ns(self.hw.t_s))  # the earliest due first
            if req.target == self.switch.active:
                self._answer(req, False, f"{req.target} is already active", self.hw.t_s, 0.0)
                continue
            self.request_running, self.started_t_s, self._wall0, self._from = (
                req,
                self.hw.t_s,
                time.perf_counter(),
                self.switch.active,
            )
            self.switch.start(req.target)
            return True
        return False

    def try_finish(self) -> np.ndarray | None:
        """Real time, at a control instant: once the lifecycle calls are done, take the new loop.
        Returns the command the DAC holds in the new loop's unit (None: the loop did not change).
        """
        if self.switch.running:
            return None
        return self._finish()

    def _finish(self) -> np.ndarray | None:
        ok, why = self.switch.result()
        req, old = self.request_running, self._from
        held = None
        if ok:
            held = self.hw.take_scheme(self.table.get(req.target).interface)
            reason = f"swap {old} -> {req.target} at t={self.hw.t_s:.3f} s done"
        else:
            reason = (
                f"swap {old} -> {req.target} at t={self.hw.t_s:.3f} s refused: {why}; {old} "
                f"stays active"
            )
        self._answer(req, ok, reason, self.hw.t_s, time.perf_counter() - self._wall0, old)
        self.request_running = None
        return held

    def _answer(
        self, req, ok: bool, reason: str, t: float, wall_s: float, old: str | None = None
    ) -> None:
        old = old or self.switch.active
        record = {
            "t_s": round(t, 6),
            "from": old,
            "to": req.target,
            "result": "ok" if ok else "refused",
            "reason": reason,
            "wall_ms": round(wall_s * 1e3, 1),
        }
        self.records.append(record)
        self.hw.report(
            DiagnosticStatus.OK if ok else DiagnosticStatus.WARN,
            SWAP_DONE if ok else SWAP_REFUSED,
            dict(record),
        )
        req.done.set_result((ok, reason))

    def swap_lockstep(self) -> np.ndarray | None:
        """Lockstep: the whole swap happens at this instant; the plant waits for it."""
        held = None
        while self.start_due():
            while self.switch.running:
                self.hw.spin_once(0.005)
            out = self._finish()
            held = out if out is not None else held
        return held
