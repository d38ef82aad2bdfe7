"""The four control schemes of the thesis (Table 4.1) as wiring choices: which motion law runs
at 1/hc, what it feeds (velocity loops, RRC torque loops, analog or 1 kHz model following)."""
from __future__ import annotations

from dataclasses import dataclass

from ct_controller_node.control_laws import CT_BASELINE, PD_BASELINE, ControllerGains
from torque_loop_node.model_following import CTCMF_BASELINE, CTDMF_BASELINE, ModelFollowingSpec


@dataclass(frozen=True)
class Scheme:
    """name, motion law (pd/ct/ect), plant input mode, and the model-following spec if any."""

    name: str
    law: str
    plant_mode: str
    gains: ControllerGains
    discrete_loop: ModelFollowingSpec | None = None
    analog_loop: ModelFollowingSpec | None = None


SCHEMES = {
    "pd": Scheme("pd", "pd", "velocity", PD_BASELINE),
    "ect": Scheme("ect", "ect", "torque", CT_BASELINE),
    "ctcmf": Scheme("ctcmf", "ct", "cmf", CT_BASELINE, analog_loop=CTCMF_BASELINE),
    "ctdmf": Scheme("ctdmf", "ct", "torque", CT_BASELINE, discrete_loop=CTDMF_BASELINE),
}
CONTROLLERS = tuple(SCHEMES)
