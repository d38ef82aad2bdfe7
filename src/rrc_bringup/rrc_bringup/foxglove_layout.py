"""The Foxglove layout shipped for the graph (`foxglove/rrcsim.json`, installed to
share/rrc_bringup/foxglove): the arm in a 3D panel (the URDF from /robot_description, moved by
/tf, with the commanded tool frame tool0_desired and both tool poses), the path error (a user
script: |p_desired - p_tool| in mm and the orientation error in 10^-3 rad, per control instant,
from /desired_pose and /tool_pose of the same stamp), the tool position commanded and actual,
the torque (and PD's velocity) commands per joint, and /diagnostics.

Open a bag with it: Foxglove > Open local file (the bag's .mcap), then Layouts > Import from
file > share/rrc_bringup/foxglove/rrcsim.json. Live: the same layout over foxglove_bridge.

Run ``python -m rrc_bringup.foxglove_layout`` to regenerate it; a test checks the committed file
is the generated one and that every message path names a field of the graph's topics. No rclpy.
"""

from __future__ import annotations

import json
from pathlib import Path

from rrc_description.k1607_reference import JOINT_NAMES

__all__ = ["LAYOUT_PATH", "PATH_ERROR_TOPIC", "layout", "message_paths"]

LAYOUT_PATH = Path(__file__).resolve().parents[1] / "foxglove" / "rrcsim.json"
PATH_ERROR_TOPIC = (
    "/studio_script/path_error"  # the user script's output (Foxglove's namespace for them)
)
JOINT_COLORS = ("#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1")

# Foxglove user script (TypeScript): the path error at each control instant, from the commanded
# and actual tool poses of the same stamp (whichever arrives first waits for the other).
PATH_ERROR_SCRIPT = """\
// rrcsim: path error per control instant (metrics_node's measures, ISO 9283), from the commanded
// (/desired_pose) and actual (/tool_pose) tool poses of the same stamp.
import { Input } from "./types";

export const inputs = ["/desired_pose", "/tool_pose"];
export const output = "%(output)s";

type Pose = {
  position: { x: number; y: number; z: number };
  orientation: { x: number; y: number; z: number; w: number };
};
type PathError = { t_s: number; translation_mm: number; orientation_mrad: number };

const waiting: Record<string, Map<number, Pose>> = {
  "/desired_pose": new Map(),
  "/tool_pose": new Map(),
};

export default function script(
  event: Input<"/desired_pose"> | Input<"/tool_pose">,
): PathError | undefined {
  const msg = event.message as { header: { stamp: { sec: number; nanosec: number } }; pose: Pose };
  const stamp = msg.header.stamp.sec * 1e9 + msg.header.stamp.nanosec;
  const other = event.topic === "/desired_pose" ? "/tool_pose" : "/desired_pose";
  const match = waiting[other].get(stamp);
  if (match === undefined) {
    waiting[event.topic].set(stamp, msg.pose);
    return undefined;
  }
  waiting[other].delete(stamp);
  const desired = event.topic === "/desired_pose" ? msg.pose : match;
  const actual = event.topic === "/tool_pose" ? msg.pose : match;
  const dx = desired.position.x - actual.position.x;
  const dy = desired.position.y - actual.position.y;
  const dz = desired.position.z - actual.position.z;
  const a = desired.orientation, b = actual.orientation;
  const dot = Math.min(1, Math.abs(a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w));
  return {
    t_s: stamp / 1e9,
    translation_mm: 1000 * Math.sqrt(dx * dx + dy * dy + dz * dz),
    orientation_mrad: 2000 * Math.acos(dot),
  };
}
""" % {"output": PATH_ERROR_TOPIC}


def _series(value: str, label: str, color: str | None = None) -> dict:
    out = {"value": value, "enabled": True, "timestampMethod": "headerStamp", "label": label}
    if color:
        out["color"] = color
    return out


def _plot(title: str, series: list[dict], y_label: str) -> dict:
    return {
        "title": title,
        "paths": series,
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
        "yAxisLabel": y_label,
    }


def layout() -> dict:
    three_d = {
        "followMode": "follow-pose",
        "followTf": "base_link",
        "scene": {
            "transforms": {"showLabel": True, "axisScale": 0.6, "labelSize": 0.06},
            "enableStats": False,
        },
        "cameraState": {
            "perspective": True,
            "distance": 3.2,
            "phi": 65,
            "thetaOffset": 40,
            "targetOffset": [0.0, -0.2, 0.9],
            "target": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.01,
            "far": 500,
        },
        "transforms": {"frame:tool0_desired": {"visible": True}, "frame:tool0": {"visible": True}},
        "topics": {
            "/desired_pose": {
                "visible": True,
                "type": "arrow",
                "arrowScale": [0.12, 0.015, 0.015],
                "color": "#59a14fff",
            },
            "/tool_pose": {
                "visible": True,
                "type": "arrow",
                "arrowScale": [0.12, 0.015, 0.015],
                "color": "#e15759ff",
            },
        },
        "layers": {
            "grid": {
                "layerId": "foxglove.Grid",
                "instanceId": "grid",
                "label": "Grid (floor, 0.5 m below the shoulder)",
                "visible": True,
                "frameLocked": True,
                "frameId": "base_link",
                "size": 4,
                "divisions": 16,
                "lineWidth": 1,
                "color": "#9aa0a6",
                "position": [0, 0, -0.5],
                "rotation": [0, 0, 0],
                "order": 1,
            },
            "arm": {
                "layerId": "foxglove.Urdf",
                "instanceId": "arm",
                "label": "RRC K-1607 (/robot_description)",
                "visible": True,
                "frameLocked": True,
                "sourceType": "topic",
                "topic": "/robot_description",
                "url": "",
                "filePath": "",
                "parameter": "",
                "framePrefix": "",
                "displayMode": "visual",
                "fallbackColor": "#ee7722",
                "order": 2,
            },
        },
        "publish": {
            "type": "point",
            "poseTopic": "/move_base_simple/goal",
            "pointTopic": "/clicked_point",
            "poseEstimateTopic": "/initialpose",
            "poseEstimateXDeviation": 0.5,
            "poseEstimateYDeviation": 0.5,
            "poseEstimateThetaDeviation": 0.26,
        },
        "imageMode": {},
    }
    config = {
        "3D!arm": three_d,
        "Plot!path_error": _plot(
            "Path error: translation (mm), orientation (10^-3 rad)",
            [
                _series(f"{PATH_ERROR_TOPIC}.translation_mm", "T error (mm)", "#e15759"),
                _series(f"{PATH_ERROR_TOPIC}.orientation_mrad", "O error (10^-3 rad)", "#4e79a7"),
            ],
            "mm, mrad",
        ),
        "Plot!tool_position": _plot(
            "Tool position (m): d = commanded, a = actual",
            [
                _series(
                    f"/{t}.pose.position.{axis}", f"{'d' if t == 'desired_pose' else 'a'} {axis}"
                )
                for axis in "xyz"
                for t in ("desired_pose", "tool_pose")
            ],
            "m",
        ),
        "Plot!torque_command": _plot(
            "Torque commands Tc (N m): ECT, CT and the 1 kHz loop",
            [
                _series(f"/torque_command.effort[{i}]", JOINT_NAMES[i], JOINT_COLORS[i])
                for i in range(7)
            ],
            "N m",
        ),
        "Plot!velocity_command": _plot(
            "Velocity commands w_c (rad/s): PD",
            [
                _series(f"/velocity_command.velocity[{i}]", JOINT_NAMES[i], JOINT_COLORS[i])
                for i in range(7)
            ],
            "rad/s",
        ),
        "DiagnosticSummary!diagnostics": {
            "minLevel": 0,
            "pinnedIds": [],
            "hardwareIdFilter": "",
            "topicToRender": "/diagnostics",
            "sortByLevel": True,
        },
        "RawMessages!run_info": {
            "topicPath": "/run_info.data",
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
            "expansion": "all",
        },
    }
    tree = {
        "direction": "row",
        "first": {
            "direction": "column",
            "first": "3D!arm",
            "second": {
                "direction": "row",
                "first": "DiagnosticSummary!diagnostics",
                "second": "RawMessages!run_info",
                "splitPercentage": 60,
            },
            "splitPercentage": 70,
        },
        "second": {
            "direction": "column",
            "first": {
                "direction": "column",
                "first": "Plot!path_error",
                "second": "Plot!tool_position",
            },
            "second": {
                "direction": "column",
                "first": "Plot!torque_command",
                "second": "Plot!velocity_command",
            },
        },
        "splitPercentage": 55,
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {
            "path_error": {"name": "rrcsim path error", "sourceCode": PATH_ERROR_SCRIPT}
        },
        "playbackConfig": {"speed": 1.0},
        "layout": tree,
    }


def message_paths(data: dict) -> list[str]:
    """Every message path the layout's panels read (Plot series, RawMessages), for the test."""
    out = []
    for panel in data["configById"].values():
        out += [p["value"] for p in panel.get("paths", [])]
        if "topicPath" in panel:
            out.append(panel["topicPath"])
    return out


def text() -> str:
    return json.dumps(layout(), indent=2) + "\n"


if __name__ == "__main__":
    LAYOUT_PATH.parent.mkdir(parents=True, exist_ok=True)
    LAYOUT_PATH.write_text(text())
    print(f"wrote {LAYOUT_PATH}")
