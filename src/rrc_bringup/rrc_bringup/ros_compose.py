"""The plant and the controllers composed into one process (`rrcsim bringup --compose`), as ROS 2
components are: the nodes stay separate (their own names, parameters, topics, lifecycle), as
ros2_control's controller manager keeps its controllers beside the hardware.
- The 1 kHz loop is hosted: the plant hands it each tick's measured values and takes its answer
  as its command at once (ArmSimNode.host, TorqueLoopNode's hosted mode), so the 1 kHz path
  crosses no process and no middleware; the loop still publishes /torque_command for every
  other listener (a recorder).
- The motion controllers (any scheme's, standby ones too) run on the plant's executor, in the
  plant's thread between ticks: their 40 Hz states, desired angles and commands go through
  Fast DDS's delivery between nodes of one process (no transport, no other process to wake).

    python -m rrc_bringup.ros_compose '<json: [[module, [ros args...]], ...]>'   (the plant last)

Each node gets its own command-line arguments (rclpy Node cli_args, global arguments ignored),
as a component container loads each component with its own parameters.
"""

from __future__ import annotations

import json
import sys

from rrc_ros.ros_main import run_node
from rrc_ros.ros_parameters import refuse_unknown

__all__ = ["COMPOSABLE", "main"]

COMPOSABLE = ("torque_loop_node.torque_loop_node", "ct_controller_node.ct_controller_node")
_HOSTED = "torque_loop_node.torque_loop_node"  # called by the plant every tick (ArmSimNode.host)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    spec = json.loads(argv[0])
    *others, (plant_module, plant_args) = spec
    if plant_module != "arm_sim_node.arm_sim_node" or any(m not in COMPOSABLE for m, _ in others):
        print(
            f"error: ros_compose takes {', '.join(COMPOSABLE)} and then arm_sim_node.arm_sim_node",
            file=sys.stderr,
        )
        return 2
    from arm_sim_node.arm_sim_node import ArmSimNode, simulate
    from ct_controller_node import ct_controller_node
    from torque_loop_node import torque_loop_node

    kinds = {
        _HOSTED: (torque_loop_node.TorqueLoopNode, torque_loop_node.autostart),
        "ct_controller_node.ct_controller_node": (
            ct_controller_node.CtControllerNode,
            ct_controller_node.autostart,
        ),
    }
    joined = []

    def make_plant():
        for module, args in others:
            node = kinds[module][0](cli_args=args, use_global_arguments=False)
            refuse_unknown(node)
            joined.append((module, node))
        return ArmSimNode(cli_args=plant_args, use_global_arguments=False)

    def serve(plant) -> int:
        for module, node in joined:
            if module == _HOSTED:
                # each tick's state is handed to it directly (ArmSimNode.host; before its
                # activation, which then takes no /joint_states subscription)
                plant.host(node)
            code = kinds[module][1](node)
            if code:
                return code
            # its callbacks (a controller's every one, the loop's /torque_demand) run in the
            # plant's thread, between ticks; Fast DDS delivers between nodes of one process
            # without a transport
            plant.spinner.add_node(node)
        code = simulate(plant)
        for _, node in joined:
            node.destroy_node()
        return code

    # the same start, signals and stop as every node (ros_main.run_node); refusals name their node
    return run_node(make_plant, serve, argv=["ros_compose"])


if __name__ == "__main__":
    sys.exit(main())
