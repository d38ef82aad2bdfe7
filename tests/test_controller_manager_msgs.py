"""controller_manager_msgs, built by `make setup` with rosidl (interfaces/controller_manager_msgs),
is ros2_control's Jazzy package: the installed definitions are the folder's, each message's
RIHS01 type hash is the one rosbags computes from the same definition over its own Jazzy
typestore (so the lifecycle_msgs, std_msgs and builtin_interfaces it nests are Jazzy's too), and
its services carry a request and its answer over DDS."""

import json
import sys
import time
from pathlib import Path

import pytest

from conftest import rclpy_in_test, ros_env

pytestmark = pytest.mark.hang_guard(
    120, "an rclpy ListControllers service in this process to answer its own client"
)

SOURCE = Path(__file__).resolve().parents[1] / "interfaces" / "controller_manager_msgs"
SHARE = Path(sys.prefix) / "share" / "controller_manager_msgs"
MESSAGES = sorted(p.stem for p in (SOURCE / "msg").glob("*.msg"))
SERVICES = sorted(p.stem for p in (SOURCE / "srv").glob("*.srv"))


def _hash(kind, name):
    described = json.loads((SHARE / kind / f"{name}.json").read_text())
    return {h["type_name"]: h["hash_string"] for h in described["type_hashes"]}[
        f"controller_manager_msgs/{kind}/{name}"
    ]


def test_the_installed_package_is_the_folders_definitions():
    assert len(MESSAGES) == 6 and len(SERVICES) == 11, (MESSAGES, SERVICES)
    for kind, names, ext in (("msg", MESSAGES, "msg"), ("srv", SERVICES, "srv")):
        for name in names:
            assert (SHARE / kind / f"{name}.{ext}").read_text() == (
                SOURCE / kind / f"{name}.{ext}"
            ).read_text(), f"{kind}/{name}: make setup has not rebuilt the package"
            assert _hash(kind, name).startswith("RIHS01_")


@pytest.mark.parametrize("name", MESSAGES)
def test_message_type_hash_is_rosbags_of_the_same_definition_over_jazzy(name):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in (SOURCE / "msg").glob("*.msg"):
        types.update(
            get_types_from_msg(path.read_text(), f"controller_manager_msgs/msg/{path.stem}")
        )
    store.register(types)
    assert _hash("msg", name) == store.hash_rihs01(f"controller_manager_msgs/msg/{name}")


def test_the_python_types_are_jazzys_fields_and_constants():
    from builtin_interfaces.msg import Duration
    from controller_manager_msgs.msg import ControllerState
    from controller_manager_msgs.srv import SwitchController

    request = SwitchController.Request()
    assert request.timeout == Duration() and request.strictness == 0
    assert (
        SwitchController.Request.BEST_EFFORT,
        SwitchController.Request.STRICT,
        SwitchController.Request.AUTO,
        SwitchController.Request.FORCE_AUTO,
    ) == (1, 2, 3, 4)
    assert list(SwitchController.Request.get_fields_and_field_types()) == [
        "activate_controllers",
        "deactivate_controllers",
        "strictness",
        "activate_asap",
        "timeout",
    ]
    assert list(SwitchController.Response.get_fields_and_field_types()) == ["ok", "message"]
    assert "chain_connections" in ControllerState.get_fields_and_field_types()


def test_a_list_controllers_service_answers_over_dds():
    import rclpy
    from controller_manager_msgs.msg import ControllerState
    from controller_manager_msgs.srv import ListControllers
    from rclpy.executors import SingleThreadedExecutor

    done = rclpy_in_test(ros_env())
    try:
        node = rclpy.create_node("cm_msgs_probe")

        def answer(request, response):
            response.controller = [ControllerState(name="probe", state="active")]
            return response

        node.create_service(ListControllers, "/probe/list_controllers", answer)
        client = node.create_client(ListControllers, "/probe/list_controllers")
        assert client.wait_for_service(timeout_sec=60.0), "hang guard: no service in 60 s"
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        future = client.call_async(ListControllers.Request())
        end = time.monotonic() + 60.0  # hang guard
        while not future.done() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        assert future.done(), "hang guard: no answer within 60 s"
        assert [(c.name, c.state) for c in future.result().controller] == [("probe", "active")]
        types = dict(node.get_service_names_and_types())
        assert types["/probe/list_controllers"] == ["controller_manager_msgs/srv/ListControllers"]
        node.destroy_node()
    finally:
        done()
