"""The shipped Foxglove layout (issue 13) is the generated one, its panel tree is whole, and every
topic and message path it reads is one the graph publishes with that field, so it shows a bag;
the RViz 2 configuration reads the graph's topics with the QoS they are offered with."""

import json
import re

import pytest

from rrc_bags.bag_tools import GRAPH_TOPICS, TYPESTORE
from rrc_bringup.foxglove_layout import LAYOUT_PATH, PATH_ERROR_TOPIC, layout, message_paths, text


def test_committed_layout_is_the_generated_one():
    assert LAYOUT_PATH.read_text() == text(), "stale: python -m rrc_bringup.foxglove_layout"
    assert json.loads(LAYOUT_PATH.read_text()) == layout()


def _leaves(tree):
    return [tree] if isinstance(tree, str) else _leaves(tree["first"]) + _leaves(tree["second"])


def test_every_panel_is_placed_once():
    data = layout()
    leaves = _leaves(data["layout"])
    assert sorted(leaves) == sorted(data["configById"]) and len(set(leaves)) == len(leaves)
    kinds = {panel.split("!")[0] for panel in leaves}
    assert {"3D", "Plot", "DiagnosticSummary"} <= kinds


def _field_type(msgtype: str, fields: list[str]):
    """The type reached by a message path's fields (name or name[index]) from msgtype."""
    current = ("msg", msgtype)
    for field in fields:
        name, index = re.fullmatch(r"(\w+)(\[\d+\])?", field).groups()
        assert current[0] == "msg", f"{field}: not a message"
        defs = dict(TYPESTORE.fielddefs[current[1]][1])
        assert name in defs, f"{current[1]} has no field {name}"
        node, spec = defs[name]
        if node.name == "SEQUENCE" or node.name == "ARRAY":
            assert index is not None, f"{name} is a sequence: index it"
            (node, spec), _ = spec
        else:
            assert index is None, f"{name} is not a sequence"
        current = ("msg", spec) if node.name == "NAME" else ("base", spec[0])
    return current


@pytest.mark.parametrize("path", message_paths(layout()))
def test_message_paths_name_fields_of_the_graph(path):
    topic, *fields = path.split(".")
    if topic == PATH_ERROR_TOPIC:  # the layout's own user script: the fields it returns
        script = layout()["userNodes"]["path_error"]["sourceCode"]
        assert f'export const output = "{PATH_ERROR_TOPIC}"' in script
        assert len(fields) == 1 and f"{fields[0]}: number" in script
        return
    assert topic in GRAPH_TOPICS, topic
    kind, leaf = _field_type(GRAPH_TOPICS[topic][0], fields)
    assert kind == "base" and (leaf == "string" if topic == "/run_info" else leaf == "float64"), (
        path,
        leaf,
    )


def test_the_3d_panel_shows_the_arm_from_the_graphs_topics():
    data = layout()
    three_d = data["configById"]["3D!arm"]
    (urdf,) = [
        layer for layer in three_d["layers"].values() if layer["layerId"] == "foxglove.Urdf"
    ]
    assert (
        urdf["sourceType"] == "topic" and GRAPH_TOPICS[urdf["topic"]][0] == "std_msgs/msg/String"
    )
    assert three_d["followTf"] == "base_link"
    assert set(three_d["topics"]) <= set(GRAPH_TOPICS)
    assert data["configById"]["DiagnosticSummary!diagnostics"]["topicToRender"] == "/diagnostics"
    script = data["userNodes"]["path_error"]["sourceCode"]
    assert 'inputs = ["/desired_pose", "/tool_pose"]' in script


def test_the_rviz_config_reads_the_graphs_topics():
    import yaml

    from rrc_bringup.foxglove_layout import LAYOUT_PATH as layout_path

    rviz = yaml.safe_load((layout_path.parents[1] / "rviz" / "rrcsim.rviz").read_text())
    manager = rviz["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "base_link"
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert {
        "rviz_default_plugins/RobotModel",
        "rviz_default_plugins/TF",
        "rviz_default_plugins/Pose",
    } <= set(displays)
    for d in manager["Displays"]:
        topic = d.get("Topic") or d.get("Description Topic")
        if topic is None:
            continue
        offered = GRAPH_TOPICS[topic["Value"]][1]
        assert (
            topic["Durability Policy"].lower().replace(" ", "_") == offered.durability.name.lower()
        ), d["Name"]
        assert topic["Reliability Policy"].lower() == offered.reliability.name.lower(), d["Name"]
