"""Launch files for a full ROS 2 install (issue 13): rrc_bringup/launch/<controller>.launch.xml
(launch XML) with per controller-and-case parameter files. No launch package here, so they are
parsed (launch XML's own substitutions evaluated by hand) and must start exactly what
`rrcsim bringup` starts: nodes, executables, parameters, remappings, for every controller and case.
"""

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from rrc_bringup.bringup import GRAPH_CASES
from rrc_bringup.launch_files import (
    LAUNCH_DIR,
    METRICS_JSON,
    REPETITIONS,
    generated,
    node_parameters,
)
from rrc_bringup.param_values import param_value
from rrc_control.schemes import SCHEMES

ROOT = Path(__file__).resolve().parents[1]
SHARE = (
    ROOT / "src" / "rrc_bringup"
)  # what colcon installs to share/rrc_bringup (setup.py data_files)
LAUNCH_ELEMENTS = {"launch", "arg", "let", "node", "param", "remap", "include"}


def test_committed_launch_files_are_the_generated_ones():
    for path, text in generated().items():
        assert path.read_text() == text, f"{path} is stale: python -m rrc_bringup.launch_files"
    committed = set((SHARE / "launch").glob("*.launch.xml")) | set(
        (SHARE / "config" / "launch").glob("*.yaml")
    )
    assert committed == set(generated()), "a launch or parameter file that nothing generates"


def _substitute(text: str, variables: dict) -> str:
    """launch XML's $(var NAME) and $(find-pkg-share PKG) (the package's share directory)."""

    def one(match):
        kind, arg = match.group(1), match.group(2)
        if kind == "var":
            return str(variables[arg])
        if kind == "find-pkg-share":
            assert arg == "rrc_bringup", arg
            return str(SHARE)
        raise AssertionError(f"substitution $({kind} {arg}) is not handled")

    return re.sub(r"\$\((\S+) ([^)]+)\)", one, text)


def _launch(path: Path, args: dict) -> list[dict]:
    """The nodes a launch file starts with these arguments, as ros2 launch would read it."""
    root = ET.parse(path).getroot()
    assert root.tag == "launch"
    assert {e.tag for e in root.iter()} <= LAUNCH_ELEMENTS
    variables = {}
    nodes = []
    for element in root:
        if element.tag == "arg":
            variables[element.get("name")] = args.get(element.get("name"), element.get("default"))
        elif element.tag == "let":
            variables[element.get("name")] = _substitute(element.get("value"), variables)
        elif element.tag == "include":
            inner = {
                a.get("name"): _substitute(a.get("value"), variables)
                for a in element.findall("arg")
            }
            nodes += _launch(Path(_substitute(element.get("file"), variables)), inner)
        elif element.tag == "node":
            name = element.get("name")
            params = {}
            for p in element.findall("param"):  # in order: a later one wins, as in ros2 launch
                if p.get("from") is not None:
                    body = yaml.safe_load(Path(_substitute(p.get("from"), variables)).read_text())
                    params.update((body.get(name) or {}).get("ros__parameters", {}))
                else:
                    params[p.get("name")] = param_value(_substitute(p.get("value"), variables))
            nodes.append(
                {
                    "package": element.get("pkg"),
                    "executable": element.get("exec"),
                    "name": name,
                    "parameters": params,
                    "remappings": [(r.get("from"), r.get("to")) for r in element.findall("remap")],
                }
            )
    return nodes


@pytest.mark.parametrize("controller", list(SCHEMES))
def test_launch_file_starts_what_rrcsim_bringup_starts(controller):
    for case in GRAPH_CASES:
        for mode in ("lockstep", "realtime"):
            launched = _launch(
                LAUNCH_DIR / f"{controller}.launch.xml", {"case": case, "mode": mode}
            )
            assert launched == node_parameters(controller, case, METRICS_JSON, mode), (
                controller,
                case,
                mode,
            )
    # and through graph.launch.xml, the controller as an argument
    assert _launch(
        LAUNCH_DIR / "graph.launch.xml", {"controller": controller, "case": "payload"}
    ) == node_parameters(controller, "payload")


def test_node_parameters_are_what_bringup_passes():
    """The reference itself: run_graph's command lines (bringup.graph_nodes + mode) read as rcl
    reads -p values; every executable is its package's console script."""
    from rrc_bringup.bringup import graph_nodes, ros_args

    nodes, _ = graph_nodes("ctdmf", "hardware_payload", REPETITIONS, METRICS_JSON)
    ours = node_parameters("ctdmf", "hardware_payload")
    assert [n["name"] for n in ours] == [
        "trajectory_node",
        "metrics_node",
        "ct_controller_node",
        "torque_loop_node",
        "arm_sim_node",
    ]
    for (module, params), node in zip(nodes, ours):
        args = ros_args(params)
        given = {args[i + 1].split(":=")[0] for i, a in enumerate(args) if a == "-p"}
        assert given | ({"mode"} if node["name"] == "arm_sim_node" else set()) == set(
            node["parameters"]
        ), node["name"]
        setup = (ROOT / "src" / node["package"] / "setup.py").read_text()
        assert f"{node['executable']} = {module}:main" in setup
    plant = ours[-1]["parameters"]
    assert (
        plant["duration_s"] > 60
        and plant["kc_scale"][0] == pytest.approx(1.15)
        and plant["payload_scale"] == 1.0
    )
    assert ours[0]["parameters"]["repetitions"] == REPETITIONS


def test_parameter_files_are_ros_parameter_files():
    from rclpy.parameter import parameter_dict_from_yaml_file

    for path in sorted((SHARE / "config" / "launch").glob("*.yaml")):
        body = yaml.safe_load(path.read_text())
        for node in body:
            values = parameter_dict_from_yaml_file(str(path), target_nodes=[node])
            assert set(values) == set(body[node]["ros__parameters"]), (path.name, node)


def test_colcon_installs_the_launch_files():
    setup = (SHARE / "setup.py").read_text()
    assert "share/{PACKAGE}/launch" in setup and "share/{PACKAGE}/config/launch" in setup
