"""The plant and the 1 kHz discrete loop composed into one process (`rrcsim bringup --compose`),
as ROS 2 components are: the nodes stay separate (their own names, parameters, topics, lifecycle).
The plant hosts the loop as ros2_control's controller manager hosts its controllers: it hands
each tick's /joint_states bytes to the loop and takes the loop's answer as its command at once
(ArmSimNode.host, TorqueLoopNode's hosted mode), so the 1 kHz path crosses no process and no
middleware; the loop still publishes /torque_command for every other listener (a recorder), and
its /torque_demand comes over the middleware, spun by the plant's executor in the plant's thread.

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

COMPOSABLE = ("torque_loop_node.torque_loop_node",)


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
    from torque_loop_node.torque_loop_node import TorqueLoopNode, autostart

    loops = []

    def make_plant():
        for _, args in others:
            node = TorqueLoopNode(cli_args=args, use_global_arguments=False)
            refuse_unknown(node)
            loops.append(node)
        return ArmSimNode(cli_args=plant_args, use_global_arguments=False)

    def serve(plant) -> int:
        for node in loops:
            # each tick's state is handed to it directly (ArmSimNode.host; before its activation,
            # which then takes no /joint_states subscription); its /torque_demand callbacks run
            # in the plant's thread, between ticks
            plant.host(node)
            code = autostart(node)
            if code:
                return code
            plant.spinner.add_node(node)
        code = simulate(plant)
        for node in loops:
            node.destroy_node()
        return code

    # the same start, signals and stop as every node (ros_main.run_node); refusals name their node
    return run_node(make_plant, serve, argv=["ros_compose"])


if __name__ == "__main__":
    sys.exit(main())
