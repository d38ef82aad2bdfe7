"""Visual shapes of the K-1607 for RViz and Foxglove (URDF <visual> elements): a cylinder per
joint housing along its axis and one per link segment from its joint to the next. Sizes are
rough (the reference publishes kinematics and masses, no geometry): they make the arm visible,
they are not its CAD and nothing computes with them (Pinocchio's model ignores visuals)."""

from __future__ import annotations

import math

__all__ = ["MATERIALS", "link_visuals", "base_visuals"]

# name -> rgba: the arm's housings grey, its links orange, the tool plate dark
MATERIALS = {
    "rrc_grey": (0.62, 0.64, 0.68, 1.0),
    "rrc_orange": (0.93, 0.47, 0.13, 1.0),
    "rrc_dark": (0.2, 0.2, 0.22, 1.0),
}
# per joint 1..7: housing radius and length (m), link segment radius (m); wrist joints smaller
HOUSING_M = (
    (0.095, 0.20),
    (0.095, 0.20),
    (0.075, 0.16),
    (0.075, 0.16),
    (0.06, 0.13),
    (0.06, 0.13),
    (0.045, 0.10),
)
SEGMENT_RADIUS_M = (0.07, 0.07, 0.055, 0.055, 0.045, 0.045, 0.035)
PEDESTAL_M = (0.12, 0.40)  # radius, height of the stand under base_link (the shoulder)
FLANGE_DISK_M = (0.05, 0.012)


def _fmt(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _cylinder(xyz, rpy, radius_m: float, length_m: float, material: str) -> list[str]:
    return [
        "    <visual>",
        f'      <origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>',
        f'      <geometry><cylinder radius="{radius_m:.9g}" length="{length_m:.9g}"/></geometry>',
        f'      <material name="{material}"/>',
        "    </visual>",
    ]


def _segment(end_m, radius_m: float, material: str) -> list[str]:
    """A cylinder from the frame's origin to end_m (m): its z axis turned onto the segment
    (URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), so z -> (sin p cos y, sin p sin y, cos p))."""
    x, y, z = end_m
    length = math.sqrt(x * x + y * y + z * z)
    if length < 1e-9:
        return []
    pitch, yaw = math.atan2(math.hypot(x, y), z), math.atan2(y, x)
    return _cylinder((x / 2, y / 2, z / 2), (0.0, pitch, yaw), radius_m, length, material)


def material_lines() -> list[str]:
    return [
        f'  <material name="{n}"><color rgba="{_fmt(c)}"/></material>'
        for n, c in MATERIALS.items()
    ]


def base_visuals() -> list[str]:
    radius, height = PEDESTAL_M
    return _cylinder(
        (0.0, 0.0, -height / 2 - HOUSING_M[0][1] / 2), (0.0, 0.0, 0.0), radius, height, "rrc_grey"
    )


def link_visuals(joint_index: int, end_m) -> list[str]:
    """Visuals of link joint_index + 1 (0-based index): the housing of its joint, along z, and
    the segment to the next joint's origin (or the flange) end_m, in the link's frame (m)."""
    radius, length = HOUSING_M[joint_index]
    lines = _cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), radius, length, "rrc_grey")
    return lines + _segment(end_m, SEGMENT_RADIUS_M[joint_index], "rrc_orange")


def flange_visuals() -> list[str]:
    radius, thickness = FLANGE_DISK_M
    return _cylinder((0.0, 0.0, -thickness / 2), (0.0, 0.0, 0.0), radius, thickness, "rrc_dark")
