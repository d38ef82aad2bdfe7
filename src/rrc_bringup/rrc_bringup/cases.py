"""The thesis's test matrix (Ch. 4.3 and Ch. 5) as plain data: what the simulated arm is and
what the controllers believe, per case."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace

import numpy as np

from arm_sim_node.plant import PlantConfig
from ct_controller_node.control_laws import ControllerGains
from rrc_description.drive_params import DriveSet
from rrc_description.payload import load_payload

from .closed_loop import ArmSetup
from .schemes import SCHEMES

# Chapter 5: the real arm's torque-loop gains differ from the nominal RRC values ("tuned by
# hand for each joint", thesis Ch. 5.2). A fixed, documented pattern of +/-15% per joint:
KC_HARDWARE_FACTOR = np.array([1.15, 0.85, 1.10, 0.90, 1.15, 0.85, 1.10])
# 16-bit resolver-to-digital conversion per joint revolution: 2 pi / 65536 = 9.6e-5 rad.
RESOLVER_LSB_RAD = 2 * np.pi / 65536
# 12-bit DAC over +/- tau_max (torque) or +/- v_max (velocity): lsb = 2 limit / 4096 per joint.
DAC_BITS = 12

CASES = ("baseline", "rate100", "payload", "payload_under", "payload_over", "no_acc", "no_acc_vel", "hardware", "hardware_payload")


@dataclass(frozen=True)
class Case:
    name: str
    description: str
    setup: ArmSetup
    gains: ControllerGains


def _hardware_drives(drives: DriveSet) -> DriveSet:
    return DriveSet(tuple(replace(j, Kc=j.Kc * f) for j, f in zip(drives.joints, KC_HARDWARE_FACTOR)))


def build_case(name: str, controller: str, drives: DriveSet) -> Case:
    """The arm, the controllers' model and the gains of one case for one controller."""
    if name not in CASES:
        raise ValueError(f"unknown case {name!r}; choose one of {', '.join(CASES)}")
    gains = SCHEMES[controller].gains
    beam = load_payload()
    cfg = PlantConfig()
    setup = ArmSetup(drives, plant_config=cfg)
    text = {
        "baseline": "Table 4.1: 40 Hz, no payload, model exact",
        "rate100": "Table 4.1 at 100 Hz (hc = 0.01 s)",
        "payload": "12.2 kg beam, known to the controllers",
        "payload_under": "beam on; controllers' model 0.75x its mass and inertia",
        "payload_over": "beam on; controllers' model 1.25x its mass and inertia",
        "no_acc": "baseline without q_d''",
        "no_acc_vel": "baseline without q_d'' and q_d'",
        "hardware": "Ch. 5: Kc off nominal, Coulomb friction, 16-bit resolvers, 12-bit DACs, no payload",
        "hardware_payload": "Ch. 5 with the beam (ECT without q_d'', as the thesis ran it)",
    }[name]
    if name == "rate100":
        gains = replace(gains, hc_s=0.01)
    elif name in ("payload", "payload_under", "payload_over"):
        estimate = {"payload": beam, "payload_under": beam.scaled(0.75), "payload_over": beam.scaled(1.25)}[name]
        setup = ArmSetup(drives, payload=beam, payload_estimate=estimate, plant_config=cfg)
    elif name == "no_acc" and controller != "pd":
        gains = replace(gains, use_acceleration=False)
    elif name == "no_acc_vel" and controller != "pd":
        gains = replace(gains, use_acceleration=False, use_velocity=False)
    elif name.startswith("hardware"):
        payload = beam if name == "hardware_payload" else None
        from arm_sim_node.plant import COMMAND_KIND
        from arm_sim_node.safety import SafetyLimits

        kind_limit = SafetyLimits(drives).bound(COMMAND_KIND[SCHEMES[controller].plant_mode])
        hw_cfg = dataclasses.replace(cfg, friction_scale=1.0, resolver_lsb_rad=RESOLVER_LSB_RAD,
                                     dac_lsb=tuple(2 * kind_limit / 2**DAC_BITS))
        setup = ArmSetup(_hardware_drives(drives), payload=payload, model_drives=drives, payload_estimate=payload, plant_config=hw_cfg)
        if name == "hardware_payload" and controller == "ect":
            gains = replace(gains, use_acceleration=False)
    return Case(name, text, setup, gains)
