"""The thesis's test matrix (rrc_control.case) turned into the blocks' set-up: what the simulated
arm is and what the controllers believe, built by the same functions the nodes use."""

from __future__ import annotations

from arm_sim_node.plant import arm_of_case
from rrc_control.case import CASES, Case, case, model_drives, payload_of
from rrc_control.schemes import SCHEMES
from rrc_description.drive_params import DriveSet

from .closed_loop import ArmSetup

__all__ = ["CASES", "Case", "case", "arm_setup"]


def arm_setup(c: Case, drives: DriveSet) -> ArmSetup:
    """The plant's and the controllers' side of case `c` from the drive file's `drives`."""
    parts = c.to_parameters()
    arm = arm_of_case(parts["arm_sim_node"], drives, SCHEMES[c.scheme].plant_loop)
    model = parts["ct_controller_node"]
    return ArmSetup(
        arm["drives"],
        payload=arm["payload"],
        model_drives=model_drives(
            drives,
            model["model_kc_scale"],
            model["jm_scale"],
            model["kf_scale"],
            model["model_jm_scale"],
        ),
        payload_estimate=payload_of(model["payload_estimate_scale"]),
        plant_config=arm["config"],
        model_coulomb_nm=tuple(model["model_coulomb_nm"]),
    )
