"""Published kinematics and mass data of the RRC K-1607 arm, as plain numbers.

Source: ../shared/reference/RRC_K1607.md, which takes them from Stephen Leake's SAL library
(sal-1.70, ``sal-math_float_rrc_k1607_nominal.adb``), citing "Robotics Research Corporation
K-1607 Mass, CG & Inertia Data", January 15, 1990. Only the figures are carried over; the model
built from them is the project's own (see ``urdf_builder``).

RRC units are pounds, inches and lb in s^2; everything leaving this module is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "INCH_M",
    "LB_KG",
    "LB_IN_S2_KG_M2",
    "TABLE_INERTIA_UNIT_KG_M2",
    "N_JOINTS",
    "JOINT_NAMES",
    "LINK_NAMES",
    "DH_A_M",
    "DH_ALPHA_RAD",
    "DH_D_M",
    "FLANGE_Z_M",
    "TOOL0_Z_M",
    "GRAVITY_M_S2",
    "SINGULAR_Q3_MARGIN_RAD",
    "SINGULAR_Q4_RAD",
    "SINGULAR_Q6_RAD",
    "MassPart",
    "BODIES",
    "CHECK_POSE_NOMINAL",
    "CHECK_INERTIA_DIAG_NOMINAL",
    "CHECK_INERTIA_OFFDIAG_NOMINAL",
    "CHECK_INERTIA_DIAG_ZERO",
    "CHECK_GRAVITY",
    "CHECK_GRAVITY_TOL_NM",
    "CHECK_INERTIA_TOL_KG_M2",
    "CHECK_WRIST_JOINTS",
    "CHECK_WRIST_REL_TOL",
]

INCH_M = 0.0254
LB_KG = 0.453592
LB_IN_S2_KG_M2 = 0.1129848
# The table's inertias are in lb in s^2 (1 lbf in s^2 = 4.44822 N x 0.0254 m x s^2). SAL's own
# constant divides by g (0.011521) and its published check values carry that error; the reference
# page was corrected and its check values below are SAL's assembly with the right constant.
TABLE_INERTIA_UNIT_KG_M2 = LB_IN_S2_KG_M2

N_JOINTS = 7
JOINT_NAMES = tuple(f"joint_{i}" for i in range(1, N_JOINTS + 1))
LINK_NAMES = tuple(f"link_{i}" for i in range(1, N_JOINTS + 1))

# Craig's modified DH, T(i-1, i) = Rx(alpha[i-1]) Tx(a[i-1]) Rz(theta[i]) Tz(d[i]); (a m, alpha
# rad, d m).
DH_A_M = (
    0.0,
    0.0,
    -5.625 * INCH_M,
    -4.250 * INCH_M,
    4.250 * INCH_M,
    -3.125 * INCH_M,
    3.125 * INCH_M,
)
DH_ALPHA_RAD = (
    0.0,
    math.pi / 2,
    -math.pi / 2,
    math.pi / 2,
    -math.pi / 2,
    math.pi / 2,
    -math.pi / 2,
)
DH_D_M = (0.0, 0.0, 27.0 * INCH_M, 0.0, 27.0 * INCH_M, 0.0, 0.0)

# Tool plate along z7: the check values use the original aluminium plate (6.6 in); the arm as
# delivered adds 5 mm (reference: "6.6 in + 0.005 m").
FLANGE_Z_M = 6.6 * INCH_M  # 0.16764 m, frame `flange`
TOOL0_Z_M = 6.6 * INCH_M + 0.005  # 0.17264 m, frame `tool0`

GRAVITY_M_S2 = 9.80665

# Singular configurations (reference): | |q3| - pi/2 | < 0.12, |q4| < 0.6, |q6| < 0.02 rad.
SINGULAR_Q3_MARGIN_RAD = 0.12
SINGULAR_Q4_RAD = 0.6
SINGULAR_Q6_RAD = 0.02


@dataclass(frozen=True)
class MassPart:
    """One lumped part of a moving body, in RRC units, as the reference tabulates it.

    The part's CM (in) and principal inertia about the CM (lb in s^2) are given in a local
    frame placed at ``origin_in`` of the joint frame and rotated by ``rot_x_rad`` about x.
    """

    mass_lb: float
    cm_in: tuple[float, float, float]
    inertia_lb_in_s2: tuple[float, float, float]
    origin_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rot_x_rad: float = 0.0
    extra_mass_kg: float = 0.0  # SI correction the reference states in kg (body 6 and 7)


_ROT = -math.pi / 2

# Roll modules (joints 1, 3, 5, 7) were not split at the joint: the reference (and SAL) keep the
# distal part's mass in the proximal link's CG and its transverse moments in the proximal link's
# Ixx/Iyy, and list only its axial moment Izz for the distal link. SAL adds that Izz alone to the
# distal clevis (body 7: Izz alone), which makes the distal link no rigid body: a lone axial
# moment breaks Ixx + Iyy >= Izz (links 1, 3, 5, 7 failed it). The distal part's own transverse
# moment (massless here, symmetric about the joint axis) gives the same kinetic energy whether
# the proximal or the distal link carries it (turning about the axis leaves it unchanged), so it
# is moved to the distal link, beside its Izz: M(q) and g(q) stay as they were, and every link is
# physical. Its size is not published; the least a body of axial moment Izz can have, Izz / 2 (a
# flat disc or ring), is taken. Joint 1's proximal link is the fixed base (not modelled): there
# is nothing to take the moment from, and link 1, which turns only about the fixed axis 1, gets
# no inertia from it either.
J1_DISTAL_IZZ = 4.1
J3_DISTAL_IZZ = 0.8
J5_DISTAL_IZZ = 0.8  # SAL reuses J3's distal Izz here; the check values carry it
J7_DISTAL_IZZ = 0.014


def _roll_distal(izz: float) -> MassPart:
    """A roll module's distal part, in the distal joint frame: Izz about the axis z and the
    flat-disc transverse moments Izz / 2 (its mass stays in the proximal link)."""
    return MassPart(0.0, (0.0, 0.0, 0.0), (izz / 2, izz / 2, izz))


# Bodies 1..7 (moving with joint i), assembled as SAL does (reference table "Mass properties"),
# except for each roll module's distal transverse moment (above): the J3 and J5 roll parts' local
# z and body 6's y are the next roll axis, so their transverse moments there lose Izz / 2.
BODIES: tuple[tuple[MassPart, ...], ...] = (
    (
        MassPart(53.0, (0.0, -1.90, -1.0), (5.7, 5.5, 3.6), rot_x_rad=_ROT),
        _roll_distal(J1_DISTAL_IZZ),
    ),
    (
        MassPart(67.5, (-0.70, 0.40, 1.20), (3.6, 2.1, 3.0)),
        MassPart(
            64.0,
            (0.0, 0.0, 13.25),
            (5.0 - J3_DISTAL_IZZ / 2, 5.0 - J3_DISTAL_IZZ / 2, 1.4),
            origin_in=(-5.625, 0.0, 0.0),
            rot_x_rad=_ROT,
        ),
    ),
    (
        MassPart(19.0, (1.50, -0.90, -0.50), (1.1, 1.3, 0.94), rot_x_rad=_ROT),
        _roll_distal(J3_DISTAL_IZZ),
    ),
    (
        MassPart(25.0, (1.25, 0.50, 0.75), (1.0, 1.2, 0.92)),
        MassPart(
            25.5,
            (0.0, 0.0, 11.25),
            (2.07 - J5_DISTAL_IZZ / 2, 2.07 - J5_DISTAL_IZZ / 2, 0.15),
            origin_in=(4.250, 0.0, 0.0),
            rot_x_rad=_ROT,
        ),
    ),
    (
        MassPart(7.5, (1.10, -0.70, -0.40), (0.33, 0.39, 0.28), rot_x_rad=_ROT),
        _roll_distal(J5_DISTAL_IZZ),
    ),
    (
        MassPart(
            15.5,
            (1.50, 0.35, 0.20),
            (0.58 - J7_DISTAL_IZZ / 2, 0.44, 0.62 - J7_DISTAL_IZZ / 2),
            extra_mass_kg=-0.5,
        ),
    ),
    (
        MassPart(
            0.0,
            (0.0, 0.0, 0.0),
            (J7_DISTAL_IZZ / 2, J7_DISTAL_IZZ / 2, J7_DISTAL_IZZ),
            extra_mass_kg=0.5,
        ),
    ),
)

# Check values (tool plate 0.16764 m, gravity (0, 0, -9.80665) m/s^2).
CHECK_POSE_NOMINAL = (0.0, -math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0)
CHECK_INERTIA_DIAG_NOMINAL = (29.05128, 42.65545, 9.77645, 7.00732, 0.24670, 0.08320, 0.00158)
CHECK_INERTIA_OFFDIAG_NOMINAL = {(1, 3): -10.77653, (2, 4): 11.27279}  # 1-based (i, j)
CHECK_INERTIA_DIAG_ZERO = (3.76650, 47.25070, 0.64986, 6.71104, 0.18957, 0.08320, 0.00158)
# Torque gravity exerts on each joint (= minus Pinocchio's holding torque g(q)), N m.
CHECK_GRAVITY = {
    "zero": ((0.0,) * 7, (0, 111.76547, 0, -25.10846, 0, -2.82928, 0)),
    "shoulder": (
        (0, 1.5708, 0, 0, 0, 0, 0),
        (0, 488.12375, -3.85611, 105.15102, -0.66430, 0.56936, 0),
    ),
    "shoulder_elbow": (
        (0, 1.5708, 0, -1.5708, 0, 0, 0),
        (0, 357.86423, -3.85612, -25.1085, 0, -2.82928, 0),
    ),
}
CHECK_GRAVITY_TOL_NM = 5e-3
CHECK_INERTIA_TOL_KG_M2 = 0.15
# The wrist diagonals (joints 5-7) are small: the reference asks them to 10% relative.
CHECK_WRIST_JOINTS = (4, 5, 6)
CHECK_WRIST_REL_TOL = 0.10
