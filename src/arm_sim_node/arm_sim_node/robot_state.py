"""The arm's tf tree, as robot_state_publisher computes it from the URDF and /joint_states: one
transform per joint, parent link -> child link, by the same forward kinematics (Pinocchio) as
/tool_pose. Plain numerics, no rclpy (the publishers are ros_robot_state).

Frames (CONVENTIONS.md): base_link -> link_1 .. link_7 (the revolute joints: moving, /tf)
-> flange -> tool0 (the fixed joints: /tf_static). Each transform is the child frame's pose in
its parent's: translation (m) and unit quaternion (x, y, z, w).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from rrc_description.robot_model import build_model
from rrc_description.urdf_builder import URDF_PATH

__all__ = ["RobotStateTree", "compose", "urdf_joints"]


def urdf_joints(urdf_text: str) -> list[tuple[str, str, str, str]]:
    """(joint name, type, parent link, child link) of every joint of a URDF, in file order."""
    root = ET.fromstring(urdf_text)
    return [(j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link")) for j in root.iter("joint")]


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
        self._joint_ids = [self.model.getJointId(name) for name, kind, _, _ in joints if kind != "fixed"]
        if len(self._joint_ids) != self.model.nq:
            raise ValueError(f"the URDF has {len(self._joint_ids)} moving joints, the model {self.model.nq}")
        self._dynamic = np.zeros((len(self.moving), 7))

    def dynamic(self, q: np.ndarray) -> np.ndarray:
        """(n_moving, 7) array of (x, y, z, qx, qy, qz, qw), row i for self.moving[i]: the child
        link's pose in its parent's at joint angles q (rad). The same array on every call."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        for row, jid in zip(self._dynamic, self._joint_ids):
            _xyz_quat(self.data.liMi[jid], row)
        return self._dynamic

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


def compose(transforms: list[np.ndarray]) -> pin.SE3:
    """The product of (x, y, z, qx, qy, qz, qw) transforms, first = outermost (base side)."""
    out = pin.SE3.Identity()
    for t in transforms:
        quat = pin.Quaternion(float(t[6]), float(t[3]), float(t[4]), float(t[5]))  # w, x, y, z
        out = out * pin.SE3(quat.matrix(), np.asarray(t[:3], dtype=float))
    return out
