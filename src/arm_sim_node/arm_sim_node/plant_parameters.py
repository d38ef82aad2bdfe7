"""The plant node's parameters (rrc_ros.ros_parameters): one table, read once at start. The
case's fields (rrc_control.case.NODE_FIELDS["arm_sim_node"]) are among them."""

from __future__ import annotations

from rrc_control.schedule import whole_ticks
from rrc_control.schemes import SCHEMES
from rrc_description.drive_params import load_drives
from rrc_ros.ros_parameters import Param, drive_scale_params

from .controller_table import ControllerTable

__all__ = ["PARAMETERS"]


def _multiple_of_tick(value: float, values: dict) -> None:
    try:
        whole_ticks(value, values["tick_s"])
    except ValueError:
        raise ValueError(
            f"must be a whole number of plant ticks (tick_s = {values['tick_s']:g} s)"
        ) from None


def _divides_periods(value: float, values: dict) -> None:
    whole_ticks(values["hc_s"], value)


def _tf_period(value: float, values: dict) -> None:
    if value:
        whole_ticks(1.0 / value, values["tick_s"], "1/tf_rate_hz")


def _user_controllers(value, values: dict) -> None:
    ControllerTable(value)


def _swap_items(value, values: dict) -> None:
    try:
        table = ControllerTable(values.get("user_controllers", ()))
    except ValueError:
        table = ControllerTable()  # user_controllers is refused by its own check
    for item in (x for x in value if x):
        at, sep, to = item.partition(":")
        try:
            if not sep or not (float(at) >= 0 and float(at) < float("inf")):
                raise ValueError("expected T_S:CONTROLLER with T_S >= 0")
            table.get(to)
        except ValueError as exc:
            raise ValueError(f"item {item!r}: expected T_S:CONTROLLER ({exc})") from None


# Every parameter of the plant (rrc_ros.ros_parameters), read once at start (read-only);
# no upper bounds but the plant's own: none of these has a physical maximum.
PARAMETERS = (
    Param(
        "mode",
        "lockstep",
        "lockstep (wait for every due command) or realtime (wall-clock paced)",
        choices=("lockstep", "realtime"),
    ),
    Param(
        "scheme",
        "ect",
        "the control scheme active at start (rrc_control.schemes): it sets the analog loop, the "
        "command "
        "topic and field, and the command period (hc_s, or every tick with the 1 kHz loop)",
        choices=tuple(SCHEMES),
    ),
    Param("case", "", "the test case's name, for the run's record (rrc_control.case)"),
    Param(
        "tick_s",
        0.001,
        "plant tick (1 kHz)",
        "s",
        low=0.0,
        low_open=True,
        check=_divides_periods,
        constraint="divides hc_s",
    ),
    Param(
        "watchdog_timeout_s",
        2.0,
        "realtime: oldest command kept (lockstep waits for a live controller)",
        "s",
        low=0.0,
        low_open=True,
    ),
    Param(
        "startup_timeout_s",
        30.0,
        "longest wait for /run_info at start and for a first publisher of the command topic "
        "(a controller still loading)",
        "s",
        low=0.0,
        low_open=True,
    ),
    Param(
        "hang_guard_s",
        300.0,
        "lockstep: longest wall-time wait for a command of a live controller, the recorder or a "
        "swap: a hang guard, never a deadline (a slow host is waited for)",
        "s",
        low=0.0,
        low_open=True,
    ),
    # A fraction of the tick, not seconds: it must stay below the tick whatever tick_s is (a
    # property test found a tick_s of 0.5 ms refused for the default wait of 0.6 ms).
    Param(
        "loop_answer_wait_ticks",
        0.6,
        "realtime, a command due every tick (the 1 kHz loop): after each state goes out, the "
        "longest wall-time wait for its answer before the tick is stepped, in ticks (the loop "
        "computes within the tick, "
        "as the real one did; a late answer: the last command is held and counted)",
        "ticks",
        low=0.0,
        high=0.95,
    ),
    Param("duration_s", 0.0, "simulated time to run (0: until stopped)", "s", low=0.0),
    Param(
        "hc_s",
        0.025,
        "the motion controllers' period: poses are published and swaps happen at its multiples",
        "s",
        low=0.0,
        low_open=True,
        check=_multiple_of_tick,
        constraint="a multiple of tick_s",
    ),
    Param(
        "switch_controllers",
        False,
        "serve runtime controller swaps (~/switch_controller; the controllers are the "
        "lifecycle nodes <scheme>_controller)",
    ),
    Param(
        "user_controllers",
        [""],
        "the user's lifecycle nodes the manager may swap to, each 'NODE:INTERFACE' (the node's "
        "name, which a swap names; the scheme whose command it sends); needs switch_controllers",
        check=_user_controllers,
        constraint="items NODE:INTERFACE, NODE a ROS node name, INTERFACE one of "
        + ", ".join(SCHEMES),
    ),
    Param(
        "swap_plan",
        [""],
        "swaps queued at start, each 'T_S:CONTROLLER' (deterministic in lockstep; the service "
        "takes more while running)",
        check=_swap_items,
        constraint="items T_S:CONTROLLER, T_S >= 0 s, CONTROLLER one of "
        + ", ".join(SCHEMES)
        + " or a node of user_controllers",
    ),
    Param(
        "payload_scale",
        0.0,
        "payload at tool0: the thesis's 12.2 kg beam with its mass and inertia x this (0: none)",
        low=0.0,
    ),
    Param(
        "require_pose_subscriber",
        False,
        "start only once /tool_pose has a subscriber (a metrics node)",
    ),
    Param(
        "recorder_lag_s",
        0.0,
        "lockstep with a recorder: at each command instant wait until the recorder has written "
        "/joint_states up to this long ago (0: no recorder)",
        "s",
        low=0.0,
    ),
    Param(
        "limits_file",
        "",
        "drive and limit parameter file (empty: the packaged drives.yaml)",
        check=lambda value, _: load_drives(value) if value else None,
        constraint="a drive file load_drives accepts",
    ),
    Param(
        "kc_scale",
        [1.0] * 7,
        "per-joint factor on each torque loop's Kc (hardware case)",
        low=0.0,
        low_open=True,
        length=7,
    ),
    Param(
        "model_kc_scale",
        [1.0] * 7,
        "the controllers' model of each torque loop's Kc, x the drive file's: what the analog "
        "model-following loop (CTCMF) is designed on",
        low=0.0,
        low_open=True,
        length=7,
    ),
    *drive_scale_params(),
    Param(
        "friction_scale",
        0.0,
        "0: no Coulomb friction (Ch. 4); 1: the drive file's (Ch. 5)",
        low=0.0,
    ),
    Param("resolver_lsb_rad", 0.0, "resolver quantum (0: ideal)", "rad", low=0.0),
    Param(
        "summary_path", "", "where to write the run's summary (JSON, rrc_ros.summary; empty: none)"
    ),
    Param(
        "tf_rate_hz",
        50.0,
        "rate of /tf (the link frames from the resolver angles) in sim time, as "
        "robot_state_publisher's "
        "publish_frequency (0: no /tf)",
        "Hz",
        low=0.0,
        check=_tf_period,
        constraint="0 or 1/tf_rate_hz a multiple of tick_s",
    ),
    Param(
        "dac_bits",
        0,
        "DAC resolution over +/- the command limit (0: ideal)",
        "bit",
        low=0,
        high=24,
    ),
)
