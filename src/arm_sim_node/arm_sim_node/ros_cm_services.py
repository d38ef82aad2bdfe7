"""ros2_control's controller manager services, served by the plant's controller manager (issue 21
item 4), so that `ros2 control list_controllers`, `switch_controllers`, `list_controller_types`
and `list_hardware_interfaces` of a full ROS 2 install work against the emulator:

- `/controller_manager/list_controllers` (controller_manager_msgs/srv/ListControllers): every
  scheme's controller node that is in the graph, with its lifecycle state as the node itself
  reports it (get_state: "active", "inactive", "unconfigured", "finalized"; "unknown" if it
  does not answer within STATE_WAIT_S), its type, rate and interfaces (controller_view);
- `/controller_manager/switch_controller` (SwitchController): read by
  controller_view.plan_switch into one scheme swap, which goes to the same swap machinery as
  `rrcsim swap` (ControllerSwitch.swap_and_wait: at the next control instant, strict, the
  existing refusals); the answer comes when the swap is done or refused: ok and the reason as
  the message ("swap ect -> pd at t=3.025 s done", or "... refused: <why>; ect stays active");
- `/controller_manager/list_controller_types` and `/controller_manager/list_hardware_interfaces`.

The user's lifecycle nodes registered with the manager (controller_table) are listed and switched
as the built-in ones, by their node's name; one in the graph that serves no get_state (not a
lifecycle node) is listed in state "unknown", at once.

They are plain callbacks on a node `controller_manager` of their own, spun by the switch
service's thread and executor (never the plant's): a switch blocks one of that executor's
threads until its swap is done, as `/arm_sim_node/switch_controller` does. Lifecycle states are
read on a node and executor of their own (`controller_manager_state_reader`), one listing at a
time. Services as ros2_control's: KEEP_ALL, RELIABLE, VOLATILE (a client with rclpy's default
QoS matches). A callback that fails answers (ok false, or empty lists) and logs; it never ends
the service thread.
"""

from __future__ import annotations

import functools
import threading

import rclpy
from controller_manager_msgs.msg import ChainConnection, ControllerState, HardwareInterface
from controller_manager_msgs.srv import (
    ListControllers,
    ListControllerTypes,
    ListHardwareInterfaces,
    SwitchController,
)
from lifecycle_msgs.srv import GetState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rrc_ros.ros_services import call_resending

from .controller_table import ControllerTable
from .controller_view import (
    DATA_TYPE,
    NOTHING_TO_SWITCH,
    SwitchRefused,
    controller_types,
    controllers,
    hardware_interfaces,
    plan_switch,
    user_controllers,
)
from .swap_request import NEXT_INSTANT

__all__ = ["CM_NODE", "SERVICE_QOS", "STATE_WAIT_S", "ControllerManagerServices"]

CM_NODE = "controller_manager"  # ros2_control's default name: `ros2 control`'s default -c
# ros2_control's controller manager serves with this QoS (controller_manager.cpp, qos_services)
SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# longest wait for a controller's get_state (s of wall time, a hang guard): a live node answers
# in ~1 ms; one busy configuring (building its model, ~1 s on a loaded host) answers after it
STATE_WAIT_S = 10.0
UNKNOWN = "unknown"  # the state of a listed node that did not answer get_state
LISTED = ("active", "inactive")  # states in which ros2_control reports a controller's interfaces


def _answering(fallback):
    """A service callback that fails still answers (fallback(response, exc)) and logs."""

    def wrap(method):
        @functools.wraps(method)
        def run(self, request, response):
            try:
                return method(self, request, response)
            except Exception as exc:  # never let one request end the service thread
                self.node.get_logger().error(f"{method.__name__}: {type(exc).__name__}: {exc}")
                return fallback(response, exc)

        return run

    return wrap


def _empty(response, _exc):
    return response


def _refused(response, exc):
    response.ok, response.message = False, f"internal error: {type(exc).__name__}: {exc}"
    return response


class ControllerManagerServices:
    """The four services on node CM_NODE, added to `switch`'s service executor (a
    ros_controller_manager.ControllerSwitch)."""

    def __init__(
        self, switch, mode: str, hc_s: float, tick_s: float, table: ControllerTable | None = None
    ):
        context = switch.service_node.context
        self.switch = switch
        self.table = table or ControllerTable()
        self.info = controllers(hc_s, tick_s)
        self.users = user_controllers(self.table, hc_s, tick_s)
        self.info.update(self.users)
        self.types = controller_types(hc_s, tick_s)
        # ros2_control's is_async: the controller runs beside the manager's loop, which takes its
        # latest output; in lockstep the plant waits for each command, as for a synchronous one
        self.is_async = mode == "realtime"
        self.node = rclpy.create_node(CM_NODE, context=context, start_parameter_services=False)
        group = ReentrantCallbackGroup()
        for kind, name, callback in (
            (ListControllers, "list_controllers", self._on_list_controllers),
            (ListControllerTypes, "list_controller_types", self._on_list_types),
            (ListHardwareInterfaces, "list_hardware_interfaces", self._on_list_interfaces),
            (SwitchController, "switch_controller", self._on_switch),
        ):
            self.node.create_service(
                kind, f"~/{name}", callback, qos_profile=SERVICE_QOS, callback_group=group
            )
        self.reader = rclpy.create_node(
            f"{CM_NODE}_state_reader", context=context, start_parameter_services=False
        )
        self.reader_executor = SingleThreadedExecutor(context=context)
        self.reader_executor.add_node(self.reader)
        self._get_state = {
            name: self.reader.create_client(GetState, f"/{name}/get_state") for name in self.info
        }
        self._reading = threading.Lock()
        switch.service_executor.add_node(self.node)

    def destroy(self) -> None:
        """After the switch service's executor has stopped (ControllerSwitch.destroy)."""
        self.node.destroy_node()
        self.reader_executor.shutdown()
        self.reader.destroy_node()

    # ------------------------------------------------------------------ lifecycle states
    def states(self) -> dict[str, str]:
        """{controller: lifecycle state label} of every controller node in the graph."""
        with self._reading:
            graph = set(self.reader.get_fully_qualified_node_names())
            out = {}
            for name, client in self._get_state.items():
                if f"/{name}" not in graph:
                    continue
                if name in self.users and not self._serves_get_state(name):
                    out[name] = UNKNOWN  # not a lifecycle node: there is nothing to ask
                    continue
                answer = call_resending(
                    client,
                    GetState.Request(),
                    lambda f, s: self.reader_executor.spin_until_future_complete(f, timeout_sec=s),
                    STATE_WAIT_S,
                )
                out[name] = answer.current_state.label if answer is not None else UNKNOWN
            return out

    def _serves_get_state(self, name: str) -> bool:
        try:
            served = dict(self.reader.get_service_names_and_types_by_node(name, "/"))
        except Exception:  # gone from the graph meanwhile
            return False
        return "lifecycle_msgs/srv/GetState" in served.get(f"/{name}/get_state", [])

    # ------------------------------------------------------------------ services
    @_answering(_empty)
    def _on_list_controllers(self, request, response):
        states = self.states()
        for name, label in states.items():
            info = self.info[name]
            c = ControllerState(
                name=name,
                state=label,
                type=info.type,
                is_async=self.is_async,
                update_rate=info.update_rate_hz,
                is_chainable=info.chainable,
            )
            if label == "active":
                c.claimed_interfaces = list(info.command_interfaces)
            if label in LISTED:
                c.required_command_interfaces = list(info.command_interfaces)
                c.required_state_interfaces = list(info.state_interfaces)
                c.reference_interfaces = list(info.reference_interfaces)
                c.chain_connections = [
                    ChainConnection(
                        name=other,
                        reference_interfaces=[
                            i.removeprefix(f"{other}/") for i in info.command_interfaces
                        ],
                    )
                    for other in info.chained_to
                    if other in states
                ]
            c.is_chained = info.chainable and any(
                states[o] == "active" and name in self.info[o].chained_to for o in states
            )
            response.controller.append(c)
        return response

    @_answering(_empty)
    def _on_list_types(self, request, response):
        response.types = [t for t, _ in self.types]
        response.base_classes = [b for _, b in self.types]
        return response

    @_answering(_empty)
    def _on_list_interfaces(self, request, response):
        states = self.states()
        claimed = {
            i
            for name, label in states.items()
            if label == "active"
            for i in self.info[name].command_interfaces
        }
        command, state = hardware_interfaces()
        available = dict.fromkeys(command, True)
        # a chainable controller's references are command interfaces too (ros2_control's
        # resource manager lists them once it is configured, available while it is active)
        for name, label in states.items():
            if label in LISTED:
                for ref in self.info[name].reference_interfaces:
                    available[f"{name}/{ref}"] = label == "active"
        response.command_interfaces = [
            HardwareInterface(
                name=i, data_type=DATA_TYPE, is_available=available[i], is_claimed=i in claimed
            )
            for i in sorted(available)
        ]
        response.state_interfaces = [
            HardwareInterface(name=i, data_type=DATA_TYPE, is_available=True, is_claimed=False)
            for i in sorted(state)
        ]
        return response

    @_answering(_refused)
    def _on_switch(self, request, response):
        try:
            target = plan_switch(
                request.activate_controllers,
                request.deactivate_controllers,
                request.strictness,
                self.switch.active,
                request.timeout.sec,
                request.timeout.nanosec,
                self.table,
            )
        except SwitchRefused as exc:
            self.node.get_logger().warning(f"switch_controller refused: {exc}")
            response.ok, response.message = False, str(exc)
            return response
        if target is None:
            response.ok, response.message = True, NOTHING_TO_SWITCH
            return response
        response.ok, response.message = self.switch.swap_and_wait(target, NEXT_INSTANT)
        return response
