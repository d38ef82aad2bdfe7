"""A test case as one value: what the simulated arm is, what its controllers believe, and the
controller's gains (thesis Ch. 4.3 and Ch. 5), for one control scheme.

Plain numbers only, so that the same value runs headless (`rrc_sim.cases.arm_setup`) and in
the node graph: `to_parameters()` gives each node's ROS parameters and `from_parameters()` reads
them back to an equal Case (a tested round trip), and every node builds its block from its own
part with the same functions the headless runner uses (`real_drives`, `model_drives`,
`payload_of`). Any case a user writes (`dataclasses.replace` of a named one, or a parameter file)
runs in both.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace

from rrc_description.drive_params import DriveSet
from rrc_description.payload import Payload, load_payload

from .gains import ControllerGains
from .schemes import SCHEMES, scheme

__all__ = [
    "Case",
    "CASES",
    "ZEROS",
    "KC_HARDWARE_FACTOR",
    "RESOLVER_LSB_RAD",
    "DAC_BITS",
    "case",
    "for_scheme",
    "real_drives",
    "model_drives",
    "payload_of",
    "NODE_FIELDS",
    "SETTABLE",
    "VECTOR_FIELDS",
    "with_settings",
    "setting_text",
    "settings_of",
]

ONES = (1.0,) * 7
ZEROS = (0.0,) * 7
# Chapter 5: the real arm's torque-loop gains differ from the nominal RRC values ("tuned by
# hand for each joint", thesis Ch. 5.2). A fixed, documented pattern of +/-15% per joint:
KC_HARDWARE_FACTOR = (1.15, 0.85, 1.10, 0.90, 1.15, 0.85, 1.10)
# 16-bit resolver-to-digital conversion per joint revolution: 2 pi / 65536 = 9.6e-5 rad.
RESOLVER_LSB_RAD = 2 * math.pi / 65536
# 12-bit DAC over +/- the command's limit (tau_max, Tc_max or v_max): lsb = 2 limit / 4096 per
# joint.
DAC_BITS = 12


@dataclass(frozen=True)
class Case:
    """name, scheme (pd, ect, ctcmf, ctdmf), description (not compared).

    The controllers: kp (s^-1 PD, s^-2 CT/ECT), kd (s^-1), hc_s (s), the feed-forward flags,
    payload_estimate_scale (their model of the beam: mass and inertia x this; 0: no payload),
    model_kc_scale (their Kc / the drive file's, per joint), model_coulomb_nm (their Coulomb
    friction at each gear output, N m; ECT feeds it forward; 0: none, as the thesis's model).
    The arm: payload_scale (the 12.2 kg beam x this at tool0; 0: none), kc_scale (real Kc / the
    drive file's, per joint), friction_scale (x the drive file's Coulomb friction),
    resolver_lsb_rad
    (0: ideal), dac_bits (0: ideal); jm_scale and kf_scale (the arm's motor rotor inertia Jm and
    drive stiffness Kf, Bf with it, / the drive file's, per joint: proprietary values the
    findings' robustness study varies; the controllers know them, as in the thesis's
    simulation), model_jm_scale (the controllers' Jm / the arm's: ECT's motor-inertia
    feed-forward N Jm/Kc of Eq. 3.57, and the torque-loop designs' Jm), speed_m_s (the ISO
    path's tool speed, Ch. 4.2: 0.25 m/s)."""

    name: str
    scheme: str
    kp: float
    kd: float
    hc_s: float
    use_acceleration: bool = True
    use_velocity: bool = True
    payload_estimate_scale: float = 0.0
    model_kc_scale: tuple[float, ...] = ONES
    model_coulomb_nm: tuple[float, ...] = ZEROS
    payload_scale: float = 0.0
    kc_scale: tuple[float, ...] = ONES
    friction_scale: float = 0.0
    resolver_lsb_rad: float = 0.0
    dac_bits: int = 0
    jm_scale: tuple[float, ...] = ONES
    kf_scale: tuple[float, ...] = ONES
    model_jm_scale: tuple[float, ...] = ONES
    speed_m_s: float = 0.25
    description: str = field(default="", compare=False)

    def __post_init__(self):
        scheme(self.scheme)  # a clear error for an unknown scheme
        for name in ("kc_scale", "model_kc_scale", "jm_scale", "kf_scale", "model_jm_scale"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 7 or not all(math.isfinite(v) and v > 0 for v in value):
                raise ValueError(
                    f"case {self.name}: {name} must be 7 positive finite factors, got "
                    f"{getattr(self, name)!r}"
                )
            object.__setattr__(self, name, value)
        value = tuple(float(v) for v in self.model_coulomb_nm)
        if len(value) != 7 or not all(math.isfinite(v) and v >= 0 for v in value):
            raise ValueError(
                f"case {self.name}: model_coulomb_nm must be 7 finite torques >= 0 (N m), got "
                f"{self.model_coulomb_nm!r}"
            )
        object.__setattr__(self, "model_coulomb_nm", value)
        for name in (
            "payload_scale",
            "payload_estimate_scale",
            "friction_scale",
            "resolver_lsb_rad",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"case {self.name}: {name} must be a finite number >= 0, got {value!r}"
                )
        if not (
            isinstance(self.speed_m_s, (int, float))
            and math.isfinite(self.speed_m_s)
            and self.speed_m_s > 0
        ):
            raise ValueError(
                f"case {self.name}: speed_m_s must be a positive finite speed (m/s), got "
                f"{self.speed_m_s!r}"
            )
        if not (isinstance(self.dac_bits, int) and 0 <= self.dac_bits <= 24):
            raise ValueError(
                f"case {self.name}: dac_bits must be an integer in [0, 24] (0: ideal), got "
                f"{self.dac_bits!r}"
            )
        self.gains.validate(scheme(self.scheme).law)

    @property
    def gains(self) -> ControllerGains:
        return ControllerGains(
            kp=self.kp,
            kd=self.kd,
            hc_s=self.hc_s,
            use_acceleration=self.use_acceleration,
            use_velocity=self.use_velocity,
        )

    def with_gains(self, gains: ControllerGains) -> "Case":
        return replace(
            self,
            kp=gains.kp,
            kd=gains.kd,
            hc_s=gains.hc_s,
            use_acceleration=gains.use_acceleration,
            use_velocity=gains.use_velocity,
        )

    def to_parameters(self) -> dict[str, dict]:
        """Each node's ROS parameters for this case ({node: {name: value}}; lists for vectors)."""
        values = asdict(self)
        values["case"] = values.pop("name")
        return {
            node: {
                k: (list(values[k]) if isinstance(values[k], tuple) else values[k]) for k in keys
            }
            for node, keys in NODE_FIELDS.items()
        }

    @classmethod
    def from_parameters(cls, parameters: dict[str, dict], description: str = "") -> "Case":
        """The Case that `to_parameters` gave `parameters` (each field read from the first node
        that carries it)."""
        values = {}
        for node, keys in NODE_FIELDS.items():
            for k in keys:
                if k not in values and k in parameters.get(node, {}):
                    values[k] = parameters[node][k]
        values["name"] = values.pop("case")
        missing = [f.name for f in fields(cls) if f.name not in values and f.name != "description"]
        if missing:
            raise ValueError(f"case parameters lack {', '.join(missing)}")
        return cls(description=description, **values)

    def parameters_record(self, drives: DriveSet) -> dict:
        """The case's true values as `rrcsim run --json` lists them under `parameters`: per joint
        the real arm's kc_scale, Coulomb friction coulomb_nm (N m at the gear output) and the
        viscous damping on the gear viscous_nm_s (N^2 Bm, N m s/rad): the keys `rrcsim identify`
        estimates."""
        coulomb = [self.friction_scale * j.coulomb for j in drives.joints]
        viscous = [j.N**2 * j.Bm for j in drives.joints]
        # the robustness study's fields, listed only where set (the named cases' records as
        # before)
        extra = {
            k: (list(getattr(self, k)) if k in VECTOR_FIELDS else getattr(self, k))
            for k in ("jm_scale", "kf_scale", "model_jm_scale", "speed_m_s")
            if getattr(self, k) != getattr(Case, k)
        }
        return {
            "case": self.name,
            "scheme": self.scheme,
            "hc_s": self.hc_s,
            "kp": self.kp,
            "kd": self.kd,
            "use_acceleration": self.use_acceleration,
            "use_velocity": self.use_velocity,
            "payload_scale": self.payload_scale,
            "payload_estimate_scale": self.payload_estimate_scale,
            "friction_scale": self.friction_scale,
            "resolver_lsb_rad": self.resolver_lsb_rad,
            "dac_bits": self.dac_bits,
            "kc_scale": list(self.kc_scale),
            "model_kc_scale": list(self.model_kc_scale),
            "coulomb_nm": coulomb,
            "viscous_nm_s": viscous,
            "model_coulomb_nm": list(self.model_coulomb_nm),
            **extra,
        }


# Which node carries which field (the plant: the real arm; the controllers: their model and gains).
NODE_FIELDS = {
    # model_kc_scale: the analog model-following loop (CTCMF) is designed on the controllers' model
    "arm_sim_node": (
        "case",
        "scheme",
        "hc_s",
        "payload_scale",
        "kc_scale",
        "friction_scale",
        "resolver_lsb_rad",
        "dac_bits",
        "model_kc_scale",
        "jm_scale",
        "kf_scale",
        "model_jm_scale",
    ),
    "ct_controller_node": (
        "scheme",
        "kp",
        "kd",
        "hc_s",
        "use_acceleration",
        "use_velocity",
        "payload_estimate_scale",
        "model_kc_scale",
        "model_coulomb_nm",
        "jm_scale",
        "kf_scale",
        "model_jm_scale",
    ),
    "torque_loop_node": (
        "hc_s",
        "payload_estimate_scale",
        "model_kc_scale",
        "jm_scale",
        "kf_scale",
        "model_jm_scale",
    ),
    "trajectory_node": ("hc_s", "speed_m_s"),
}


def _scaled(drives: DriveSet, kc=ONES, jm=ONES, kf=ONES) -> DriveSet:
    """`drives` with each joint's Kc, Jm and Kf (Bf with it: Kf/Bf kept) times its factor."""
    if all(float(f) == 1.0 for f in (*kc, *jm, *kf)):
        return drives
    return DriveSet(
        tuple(
            replace(
                j, Kc=j.Kc * float(a), Jm=j.Jm * float(b), Kf=j.Kf * float(c), Bf=j.Bf * float(c)
            )
            for j, a, b, c in zip(drives.joints, kc, jm, kf)
        )
    )


def real_drives(drives: DriveSet, kc_scale, jm_scale=ONES, kf_scale=ONES) -> DriveSet:
    """The simulated arm's drives: the drive file's with each Kc scaled (the hardware case), and
    each Jm and Kf (jm_scale, kf_scale: the findings' robustness study)."""
    return _scaled(drives, kc_scale, jm_scale, kf_scale)


def model_drives(
    drives: DriveSet, model_kc_scale, jm_scale=ONES, kf_scale=ONES, model_jm_scale=ONES
) -> DriveSet:
    """The controllers' model of the drives: the drive file's (the arm's Jm and Kf, which they
    know, and their own Kc unless identified otherwise; their Jm x model_jm_scale)."""
    jm = tuple(float(a) * float(b) for a, b in zip(jm_scale, model_jm_scale))
    return _scaled(drives, model_kc_scale, jm, kf_scale)


def payload_of(scale: float) -> Payload | None:
    """The beam scaled by `scale` (mass and inertia; 1: the thesis's 12.2 kg beam), None for 0."""
    if scale == 0:
        return None
    beam = load_payload()
    return beam if scale == 1 else beam.scaled(scale)


def _base(name: str, scheme_name: str, description: str) -> Case:
    g = SCHEMES[scheme_name].gains
    return Case(
        name,
        scheme_name,
        g.kp,
        g.kd,
        g.hc_s,
        g.use_acceleration,
        g.use_velocity,
        description=description,
    )


def _hardware(c: Case) -> Case:
    return replace(
        c,
        kc_scale=KC_HARDWARE_FACTOR,
        friction_scale=1.0,
        resolver_lsb_rad=RESOLVER_LSB_RAD,
        dac_bits=DAC_BITS,
    )


def _no_acc(c: Case) -> Case:
    return c if c.scheme == "pd" else replace(c, use_acceleration=False)


# The thesis's test matrix: name -> (description, what it changes from the scheme's baseline).
CASES = {
    "baseline": ("Table 4.1: 40 Hz, no payload, model exact", lambda c: c),
    "rate100": ("Table 4.1 at 100 Hz (hc = 0.01 s)", lambda c: replace(c, hc_s=0.01)),
    "payload": (
        "12.2 kg beam, known to the controllers",
        lambda c: replace(c, payload_scale=1.0, payload_estimate_scale=1.0),
    ),
    "payload_under": (
        "beam on; controllers' model 0.75x its mass and inertia",
        lambda c: replace(c, payload_scale=1.0, payload_estimate_scale=0.75),
    ),
    "payload_over": (
        "beam on; controllers' model 1.25x its mass and inertia",
        lambda c: replace(c, payload_scale=1.0, payload_estimate_scale=1.25),
    ),
    "no_acc": ("baseline without q_d''", _no_acc),
    "no_acc_vel": (
        "baseline without q_d'' and q_d'",
        lambda c: (
            c if c.scheme == "pd" else replace(c, use_acceleration=False, use_velocity=False)
        ),
    ),
    "hardware": (
        "Ch. 5: Kc off nominal, Coulomb friction, 16-bit resolvers, 12-bit DACs, no payload",
        _hardware,
    ),
    "hardware_payload": (
        "Ch. 5 with the beam (ECT without q_d'', as the thesis ran it)",
        lambda c: (_no_acc if c.scheme == "ect" else (lambda x: x))(
            replace(_hardware(c), payload_scale=1.0, payload_estimate_scale=1.0)
        ),
    ),
}


def for_scheme(c: Case, scheme_name: str) -> Case:
    """Case `c` under another scheme: the named case's own values for it (a thesis case), else
    `c` with that scheme's baseline kp and kd (a user's case; period and flags kept)."""
    if c.name in CASES and c == case(c.name, c.scheme):
        return case(c.name, scheme_name)
    g = SCHEMES[scheme_name].gains
    return replace(c, scheme=scheme_name, kp=g.kp, kd=g.kd)


def case(name: str, scheme_name: str) -> Case:
    """The named case of the thesis's matrix for one scheme."""
    if name not in CASES:
        raise ValueError(f"unknown case {name!r}; choose one of {', '.join(CASES)}")
    scheme(scheme_name)
    description, change = CASES[name]
    return change(_base(name, scheme_name, description))


# The fields `rrcsim run --set KEY=VALUE` (and a sweep's rows) may change on a named case.
SETTABLE = tuple(f.name for f in fields(Case) if f.name not in ("name", "scheme", "description"))
VECTOR_FIELDS = (
    "kc_scale",
    "model_kc_scale",
    "model_coulomb_nm",
    "jm_scale",
    "kf_scale",
    "model_jm_scale",
)
_FLAGS = ("use_acceleration", "use_velocity")


def _value_of(key: str, raw):
    """A settable field's value from its text (as `setting_text` writes it) or from a plain
    value."""
    if key not in SETTABLE:
        raise ValueError(f"--set {key}: not a case field; choose one of {', '.join(SETTABLE)}")
    try:
        if key in VECTOR_FIELDS:
            items = raw.split(",") if isinstance(raw, str) else list(raw)
            return tuple(float(v) for v in items)
        if key in _FLAGS:
            if isinstance(raw, bool):
                return raw
            if str(raw).lower() in ("true", "false"):
                return str(raw).lower() == "true"
            raise ValueError("expected true or false")
        if key == "dac_bits":
            if isinstance(raw, float) or (
                isinstance(raw, str) and not raw.strip().lstrip("-").isdigit()
            ):
                raise ValueError("expected an integer")
            return int(raw)
        return float(raw)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--set {key}={raw!r}: {exc}") from None


def with_settings(c: Case, settings: Mapping[str, object]) -> Case:
    """Case `c` with the settable fields in `settings` replaced ({key: text or value}); the case
    checks the result as any Case (an error names the field)."""
    return replace(c, **{k: _value_of(k, v) for k, v in settings.items()})


def setting_text(key: str, value) -> str:
    """`value` of field `key` as `--set` reads it back exactly (floats by repr: they
    round-trip)."""
    value = _value_of(key, value)
    if key in VECTOR_FIELDS:
        return ",".join(repr(float(v)) for v in value)
    if key in _FLAGS:
        return "true" if value else "false"
    return str(value) if key == "dac_bits" else repr(float(value))


def settings_of(c: Case, base: Case) -> dict[str, str]:
    """The `--set` texts that turn `base` into `c` (the fields where they differ)."""
    return {
        k: setting_text(k, getattr(c, k)) for k in SETTABLE if getattr(c, k) != getattr(base, k)
    }
