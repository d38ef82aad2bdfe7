"""The arm's rigid-body model: a constant Pinocchio Model built from the URDF, payload optional.

Pinocchio style: the Model is the description and never changes after it is built; every
computation takes a Data (the workspace) made by ``model.createData()``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from . import k1607_reference as ref
from .payload import Payload
from .urdf_builder import URDF_PATH

__all__ = [
    "FLANGE_FRAME",
    "TOOL_FRAME",
    "DESIRED_TOOL_FRAME",
    "build_model",
    "inertia_matrix",
    "symmetric_from_upper",
    "holding_torque",
    "tool_pose",
]

FLANGE_FRAME = "flange"
TOOL_FRAME = "tool0"
DESIRED_TOOL_FRAME = (
    "tool0_desired"  # on /tf: the commanded tool pose (/desired_pose) in base_link
)


def build_model(payload: Payload | None = None) -> pin.Model:
    """Pinocchio model of the K-1607 (gravity (0, 0, -9.80665) m/s^2), `payload` fixed at tool0.

    The payload's inertia is added to link_7's (a rigid attachment changes nothing else).
    """
    model = pin.buildModelFromUrdf(str(URDF_PATH))
    model.gravity.linear = np.array([0.0, 0.0, -ref.GRAVITY_M_S2])
    if payload is not None:
        tool = model.frames[model.getFrameId(TOOL_FRAME)]
        beam = pin.Inertia(
            payload.mass_kg, np.asarray(payload.com_m), np.asarray(payload.inertia_kg_m2)
        )
        joint_id = tool.parentJoint
        model.inertias[joint_id] = model.inertias[joint_id] + tool.placement.act(beam)
    return model


def inertia_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia M(q) of Eq. 2.1, kg m^2 (full symmetric; Pinocchio fills the upper
    half)."""
    return symmetric_from_upper(pin.crba(model, data, q))


_UPPER = np.triu(np.ones((7, 7), dtype=bool))
_STRICTLY_UPPER = np.triu(np.ones((7, 7), dtype=bool), 1)


def symmetric_from_upper(upper: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose upper triangle Pinocchio filled (crba, computeMinverse), any
    leading lane axes: np.triu(m) + np.triu(m, 1).T with precomputed masks (the same values,
    3x faster than np.triu, which builds its mask on every call)."""
    return np.where(_UPPER, upper, 0.0) + np.swapaxes(
        np.where(_STRICTLY_UPPER, upper, 0.0), -1, -2
    )


def holding_torque(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """g(q) of Eq. 2.1, N m: the torque that holds the arm still (minus what the reference's check
    values list)."""
    return pin.computeGeneralizedGravity(model, data, q)


def tool_pose(model: pin.Model, data: pin.Data, q: np.ndarray, frame: str = TOOL_FRAME) -> pin.SE3:
    """Pose of `frame` in base_link (translation m, rotation matrix) by forward kinematics."""
    pin.forwardKinematics(model, data, q)
    return pin.updateFramePlacement(model, data, model.getFrameId(frame)).copy()
