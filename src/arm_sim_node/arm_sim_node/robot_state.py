"""The arm's tf tree, as robot_state_publisher computes it from the URDF and /joint_states: one
transform per joint, parent link -> child link, by the same forward kinematics (Pinocchio) as
/tool_pose. Plain numerics, no rclpy (the publishers are ros_robot_state).

Frames (CONVENTIONS.md): base_link -> link_1 .. link_7 (the revolute joints: moving, /tf)
-> flange -> tool0 (the fixed joints: /tf_static). Each transform is the child frame's pose in
its parent's: translation (m) and unit quaternion (x, y, z, w).

Cost (it runs inside the 1 kHz loop at every /tf instant): each joint of this arm is a revolute
joint about its own z (Pinocchio's JointModelRZ), so its transform is the model's joint placement
times Rz(q): a constant translation and q_placement * (0, 0, sin q/2, cos q/2), for all seven in
one numpy expression; `TfCdr` writes them into a preallocated serialized tf2_msgs/TFMessage.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from rrc_description.robot_model import build_model
from rrc_description.urdf_builder import URDF_PATH

__all__ = ["RobotStateTree", "TfCdr", "compose", "urdf_joints"]


def urdf_joints(urdf_text: str) -> list[tuple[str, str, str, str]]:
    """(joint name, type, parent link, child link) of every joint of a URDF, in file order."""
    root = ET.fromstring(urdf_text)
    return [
        (j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
        for j in root.iter("joint")
    ]


def _xyz_quat(placement: pin.SE3, out: np.ndarray) -> None:
    """placement -> out[:] = (x, y, z m, qx, qy, qz, qw)."""
    out[:3] = placement.translation
    out[3:] = pin.Quaternion(placement.rotation).coeffs()  # Eigen's order: x, y, z, w


class RobotStateTree:
    """The transforms of the URDF's joints at joint angles q (rad). Block: stateless (a Model,
    constant, and its own Data as workspace). dynamic(q) writes into one preallocated array."""

    def __init__(self, urdf_text: str | None = None):
        self.urdf = URDF_PATH.read_text() if urdf_text is None else urdf_text
        self.model = build_model()  # kinematics only: a payload changes no frame
        self.data = self.model.createData()
        joints = urdf_joints(self.urdf)
        self.moving = [(p, c) for _, kind, p, c in joints if kind != "fixed"]
        self.fixed = [(p, c) for _, kind, p, c in joints if kind == "fixed"]
        self._joint_ids = [
            self.model.getJointId(name) for name, kind, _, _ in joints if kind != "fixed"
        ]
        if len(self._joint_ids) != self.model.nq:
            raise ValueError(
                f"the URDF has {len(self._joint_ids)} moving joints, the model {self.model.nq}"
            )
        kinds = {self.model.joints[j].shortname() for j in self._joint_ids}
        if kinds != {"JointModelRZ"}:
            raise ValueError(
                f"RobotStateTree takes revolute joints about their z axis only, the model has "
                f"{sorted(kinds)}"
            )
        self._dynamic = np.zeros((len(self.moving), 7))
        placements = np.zeros((len(self.moving), 7))
        for row, jid in zip(placements, self._joint_ids):
            _xyz_quat(self.model.jointPlacements[jid], row)
        self._dynamic[:, :3] = placements[
            :, :3
        ]  # Rz(q) turns about the joint's origin: the offset stays
        self._ax, self._ay, self._az, self._aw = (placements[:, k].copy() for k in range(3, 7))

    def dynamic(self, q: np.ndarray) -> np.ndarray:
        """(n_moving, 7) array of (x, y, z, qx, qy, qz, qw), row i for self.moving[i]: the child
        link's pose in its parent's at joint angles q (rad), i.e. Pinocchio's liMi. The same
        array on every call."""
        half = 0.5 * np.asarray(q, dtype=float)
        bz, bw = np.sin(half), np.cos(half)
        ax, ay, az, aw, out = self._ax, self._ay, self._az, self._aw, self._dynamic
        # Hamilton product placement * (0, 0, bz, bw)
        out[:, 3] = ax * bw + ay * bz
        out[:, 4] = ay * bw - ax * bz
        out[:, 5] = aw * bz + az * bw
        out[:, 6] = aw * bw - az * bz
        return out

    def static(self) -> np.ndarray:
        """(n_fixed, 7) array for self.fixed: each fixed child frame in its parent's (the URDF's
        joint origins, through Pinocchio's frame placements)."""
        out = np.zeros((len(self.fixed), 7))
        for row, (parent, child) in zip(out, self.fixed):
            p, c = (self.model.frames[self.model.getFrameId(n)] for n in (parent, child))
            if p.parentJoint != c.parentJoint:
                raise ValueError(f"fixed joint {parent} -> {child} spans two moving joints")
            _xyz_quat(p.placement.inverse() * c.placement, row)
        return out


class TfCdr:
    """A tf2_msgs/msg/TFMessage of fixed frames, serialized once (CDR little-endian, as ROS 2's
    middleware writes it: 4-byte encapsulation header, then 4-aligned counts, strings and
    32-bit stamps, 8-aligned doubles) and rewritten in place: `write(sec, nanosec, rows)` sets
    every transform's stamp and its (x, y, z, qx, qy, qz, qw), and returns the bytes, ready for a
    raw publish. The layout is computed here; ros_robot_state checks it against rclpy's."""

    def __init__(self, frames: list[tuple[str, str]]):
        payload = bytearray(len(frames).to_bytes(4, "little"))
        stamps, values = [], []

        def align(n: int) -> None:
            payload.extend(bytes(-len(payload) % n))

        for parent, child in frames:
            align(4)
            stamps.append(len(payload))
            payload.extend(bytes(8))
            for name in (parent, child):
                align(4)
                raw = name.encode() + b"\0"
                payload.extend(len(raw).to_bytes(4, "little") + raw)
            align(8)
            values.append(len(payload))
            payload.extend(bytes(7 * 8))
        self.buffer = bytearray(b"\x00\x01\x00\x00") + payload  # CDR_LE, no options
        self._u32 = np.frombuffer(self.buffer, dtype="<u4")
        self._f64 = np.frombuffer(
            self.buffer, dtype="<f8", offset=4, count=(len(self.buffer) - 4) // 8
        )
        self._sec = np.array([(4 + p) // 4 for p in stamps])
        self._values = np.concatenate([np.arange(7) + p // 8 for p in values])

    def write(self, sec: int, nanosec: int, rows: np.ndarray) -> bytes:
        self._u32[self._sec] = sec
        self._u32[self._sec + 1] = nanosec
        self._f64[self._values] = rows.ravel()
        return bytes(self.buffer)


def compose(transforms: list[np.ndarray]) -> pin.SE3:
    """The product of (x, y, z, qx, qy, qz, qw) transforms, first = outermost (base side)."""
    out = pin.SE3.Identity()
    for t in transforms:
        quat = pin.Quaternion(float(t[6]), float(t[3]), float(t[4]), float(t[5]))  # w, x, y, z
        out = out * pin.SE3(quat.matrix(), np.asarray(t[:3], dtype=float))
    return out
