"""Motion-controller gains (Table 4.1) and the law names: plain values, checked by the laws' own
rules."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LAWS", "LAW_OUTPUT", "GainError", "ControllerGains", "PD_BASELINE", "CT_BASELINE"]

LAWS = ("pd", "ct", "ect")
# what each law computes: w_c (rad/s, Eq. 3.1), Td (N m, Eq. 2.2), Tc (N m, Eq. 3.57)
LAW_OUTPUT = {"pd": "velocity", "ct": "torque_demand", "ect": "torque"}


class GainError(ValueError):
    """Controller gains or settings that cannot be used; the message names the parameter."""


@dataclass(frozen=True)
class ControllerGains:
    """kp (s^-1 for PD, s^-2 for CT/ECT), kd (s^-1), hc_s (s); feed-forward flags of Ch. 4.3.4."""

    kp: float
    kd: float = 0.0
    hc_s: float = 0.025
    use_acceleration: bool = True  # False: drop q_d''
    use_velocity: bool = True  # False: drop q_d' as well (only with use_acceleration False)

    def validate(self, law: str) -> None:
        if law not in LAWS:
            raise GainError(f"unknown control law {law!r}; choose one of {', '.join(LAWS)}")
        for name in ("kp", "hc_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise GainError(f"{law}: {name} must be positive and finite, got {value!r}")
        if law != "pd" and not (np.isfinite(self.kd) and self.kd > 0.0):
            raise GainError(f"{law}: kd must be positive and finite, got {self.kd!r}")
        if self.use_acceleration and not self.use_velocity:
            raise GainError(f"{law}: dropping q_d' while keeping q_d'' is not a thesis case")


PD_BASELINE = ControllerGains(kp=6.0, hc_s=0.025)  # Table 4.1
CT_BASELINE = ControllerGains(kp=200.0, kd=20.0, hc_s=0.025)  # Table 4.1 (ECT, CTCMF, CTDMF)
