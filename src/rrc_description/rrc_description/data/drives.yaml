# Drive, torque-loop, velocity-loop and safety parameters of the RRC K-1607 emulation.
# The real values are proprietary (thesis, Ch. 3.3.1). Every value carries its reason:
#   catalog:    harmonic-drive catalog anchor (reference/RRC_K1607.md, CSG series)
#   catalog+estimate: a catalog value combined with an estimated part (the torque transducer)
#   constraint: chosen so that a fact the thesis states holds (tested in tests/)
#   estimate:   engineering estimate, no source
# Units: N (-), Jm kg m^2, Bm N m s/rad (motor side), Kf N m/rad, Bf and Bl N m s/rad, Kc (-),
# T1 and T2 s, Kv N m s/rad, Ki N m/rad, coulomb N m (at the gear output), q rad, v_max rad/s,
# tau_max N m (on commanded Tc and measured Ts).
# Design rule: every joint's locked-link drive frequency sqrt(Kf/(N^2 Jm)) is joint 1's 154.5
# rad/s with the same damping, so one normalised RRC loop (N Kc, T1, T2) serves all joints.
joint_1:
  N:       160        # catalog: CSG-50 ratio 160 (ratios 50-160); shoulder module
  Jm:      9.8225e-05 # constraint: N^2 Jm = Kf / 154.47^2 so the Eq. 3.12 poles sit at -12 +/- j154 (thesis)
  Bm:      0.0014199  # constraint: (N^2 Bm + Bf) / (N^2 Jm) = 24 s^-1, the real part -12 of those poles
  Kf:      60000      # catalog+estimate: CSG-50 K1 250e3 in series with the torque transducer (estimate 79e3); soft enough that CTCMF passes the small-gain test at joint 1's min Jl
  Bf:      24         # estimate: flexspline material damping, Kf/Bf = 2500 rad/s (zero far left, thesis)
  Bl:      3.0        # constraint: -Bl/Jl spans -0.54 to -0.070 over the central 90% of poses (thesis: -0.06 to -0.6)
  Kc:      0.01225    # constraint: N Kc = 1.96 gives 300-500 rad/s loop bandwidth at median and max Jl (thesis)
  T1:      0.00219    # constraint: lead zero at 457 rad/s, tuned with Kc for the 300-500 rad/s bandwidth
  T2:      0.000274   # constraint: lead ratio T1/T2 = 8, stable for every Jl in range (Routh, tested)
  Kv:      400.0      # estimate: velocity-loop bandwidth 67 rad/s at min Jeq, 2.2 rad/s at max Jeq with payload
  Ki:      800.0      # estimate: PI zero at 2 rad/s, removes the gravity droop of a P-only velocity loop
  coulomb: 15.0       # estimate: ~2% of the 900 N m limit; used by the Chapter 5 hardware case
  q_min:   -2.9       # estimate: +/-166 deg roll range, hard stops not published
  q_max:   2.9        # estimate: symmetric with q_min
  v_max:   2.2        # catalog: CSG-50 max input 3500 rpm / 160 = 2.3 rad/s; the ISO circle passes 0.15 m from axis 1 and asks 1.7 rad/s, PD transients more
  tau_max: 2000       # catalog: CSG-50 ratio 160 momentary peak ~2200 N m: the ISO start and corner are velocity steps by design (Ch. 4.2.1) and ask short peaks
joint_2:
  N:       160        # catalog: CSG-50 ratio 160; same shoulder module as joint 1
  Jm:      9.8225e-05 # constraint: same module as joint 1
  Bm:      0.0014199  # constraint: same module as joint 1
  Kf:      60000      # catalog+estimate: as joint 1
  Bf:      24         # estimate: Kf/Bf = 2500 rad/s as joint 1
  Bl:      3.0        # estimate: same bearings as joint 1
  Kc:      0.01225    # constraint: N Kc = 1.96, the joint 1 design on the same drive
  T1:      0.00219    # constraint: joint 1 design
  T2:      0.000274   # constraint: joint 1 design
  Kv:      1000.0     # estimate: velocity-loop bandwidth 34 rad/s at min Jeq, 5.4 rad/s at max with payload
  Ki:      2000.0     # estimate: PI zero at 2 rad/s, holds the 490 N m gravity load without droop
  coulomb: 15.0       # estimate: as joint 1
  q_min:   -2.0       # estimate: +/-115 deg shoulder pitch
  q_max:   2.0        # estimate: symmetric
  v_max:   1.5        # catalog: CSG-50 max input 3500 rpm / 160 = 2.3 rad/s, margin 35%
  tau_max: 2000       # catalog: as joint 1; gravity 488 N m unloaded, ~680 N m with payload
joint_3:
  N:       160        # catalog: CSG-40 ratio 160; elbow roll module
  Jm:      4.0927e-05 # constraint: N^2 Jm = Kf / 154.47^2, the joint 1 drive frequency on a smaller module
  Bm:      0.00059163 # constraint: real part -12 s^-1 as joint 1
  Kf:      25000      # catalog+estimate: CSG-40 K1 130e3 in series with the torque transducer (estimate 31e3)
  Bf:      10         # estimate: Kf/Bf = 2500 rad/s
  Bl:      0.5        # estimate: bearing damping scaled with module size
  Kc:      0.01225    # constraint: N Kc = 1.96: same normalised loop as joint 1 (drive frequency equal)
  T1:      0.00219    # constraint: joint 1 design
  T2:      0.000274   # constraint: joint 1 design
  Kv:      100.0      # estimate: velocity-loop bandwidth 60 rad/s at min Jeq, 1.7 rad/s at max with payload
  Ki:      200.0      # estimate: PI zero at 2 rad/s
  coulomb: 6.0        # estimate: ~2% of the limit
  q_min:   -2.9       # estimate: roll joint
  q_max:   2.9        # estimate: symmetric
  v_max:   2.0        # catalog: CSG-40 max input 4000 rpm / 160 = 2.6 rad/s, margin 23%
  tau_max: 1200       # catalog: CSG-40 ratio 160 momentary peak ~1300 N m, 8% margin; with the real inertias ECT with an overestimated payload asks 1001 N m at joint 3
joint_4:
  N:       160        # catalog: CSG-40 ratio 160; elbow pitch module
  Jm:      4.0927e-05 # constraint: as joint 3
  Bm:      0.00059163 # constraint: as joint 3
  Kf:      25000      # catalog+estimate: as joint 3
  Bf:      10         # estimate: Kf/Bf = 2500 rad/s
  Bl:      0.5        # estimate: as joint 3
  Kc:      0.01225    # constraint: N Kc = 1.96 as joint 1
  T1:      0.00219    # constraint: joint 1 design
  T2:      0.000274   # constraint: joint 1 design
  Kv:      300.0      # estimate: velocity-loop bandwidth 29 rad/s at min Jeq, 6.2 rad/s at max
  Ki:      600.0      # estimate: PI zero at 2 rad/s
  coulomb: 6.0        # estimate: as joint 3
  q_min:   -2.4       # estimate: +/-137 deg elbow pitch
  q_max:   2.4        # estimate: symmetric
  v_max:   2.0        # catalog: as joint 3
  tau_max: 1200       # catalog: as joint 3; gravity 105 N m unloaded, ~215 N m with payload
joint_5:
  N:       100        # catalog: CSG-25 ratio 100; wrist module
  Jm:      5.0291e-05 # constraint: N^2 Jm = Kf / 154.47^2 as joint 1
  Bm:      0.00072699 # constraint: real part -12 s^-1 as joint 1
  Kf:      12000      # catalog+estimate: CSG-25 K1 31e3 in series with the torque transducer (estimate 20e3)
  Bf:      4.8        # estimate: Kf/Bf = 2500 rad/s
  Bl:      0.05       # estimate: small wrist bearings
  Kc:      0.0196     # constraint: N Kc = 1.96 as joint 1
  T1:      0.00219    # constraint: joint 1 design
  T2:      0.000274   # constraint: joint 1 design
  Kv:      30.0       # estimate: velocity-loop bandwidth 42 rad/s at min Jeq, 3.4 rad/s at max
  Ki:      60.0       # estimate: PI zero at 2 rad/s
  coulomb: 2.0        # estimate: ~2% of the limit
  q_min:   -2.9       # estimate: roll joint
  q_max:   2.9        # estimate: symmetric
  v_max:   3.0        # catalog: CSG-25 max input 5600 rpm / 100 = 5.9 rad/s, margin 50%
  tau_max: 250        # catalog: CSG-25 ratio 100 momentary peak ~280 N m
joint_6:
  N:       100        # catalog: CSG-25 ratio 100; wrist pitch module
  Jm:      5.0291e-05 # constraint: as joint 5
  Bm:      0.00072699 # constraint: as joint 5
  Kf:      12000      # catalog+estimate: as joint 5
  Bf:      4.8        # estimate: Kf/Bf = 2500 rad/s
  Bl:      0.05       # estimate: as joint 5
  Kc:      0.0196     # constraint: N Kc = 1.96 as joint 1
  T1:      0.00219    # constraint: joint 1 design
  T2:      0.000274   # constraint: joint 1 design
  Kv:      30.0       # estimate: velocity-loop bandwidth 43 rad/s at min Jeq, 4.2 rad/s at max
  Ki:      60.0       # estimate: PI zero at 2 rad/s
  coulomb: 2.0        # estimate: as joint 5
  q_min:   -2.0       # estimate: +/-115 deg wrist pitch
  q_max:   2.0        # estimate: symmetric
  v_max:   3.0        # catalog: as joint 5
  tau_max: 250        # catalog: as joint 5
joint_7:
  # The tool roll's link inertia spans 0.0016 kg m^2 (unloaded) to 3.0 (rated payload), 1900x.
  # Joint 1's loop cannot serve it: CTCMF's small-gain margin falls with Kf/Jl_min and with a fast
  # lead (SPEC 4; measured: 1/|M|min 0.043 at Kf = 6000, T2 = 0.27 ms), and a lead pole above the
  # 1 kHz loop's Nyquist frequency (3142 rad/s) makes the CTDMF design model differ from the
  # sampled plant. Derivation (rrcsim analyze: stability map): slow the lead below Nyquist, pick
  # the stiffest Kf with 1/|M|min >= 1.5, then Kc for 400 rad/s bandwidth with the beam on.
  N:       100        # catalog: CSG-20 ratio 100; tool roll
  Jm:      4.1910e-06 # constraint: N^2 Jm = Kf / 154.47^2, joint 1's drive frequency (a 42 g cm^2 servo rotor)
  Bm:      6.0584e-05 # constraint: (N^2 Bm + Bf) / (N^2 Jm) = 24 s^-1, joint 1's damping
  Kf:      1000       # constraint: CTCMF small gain 1/|M|min = 1.56 at the unloaded Jl (Fig. 3.19), 1.04 at Kf = 1500; CSG-20 K1 16e3 in series with a compliant transducer (1.07e3)
  Bf:      0.4        # estimate: Kf/Bf = 2500 rad/s as joint 1
  Bl:      0.005      # estimate: tool-roll bearing; -Bl/Jl = -3.2 rad/s unloaded
  Kc:      0.0107     # constraint: N Kc = 1.07 puts the loop bandwidth at 400 rad/s with the beam on, 398 at rated payload (thesis: 300-500)
  T1:      0.004      # constraint: lead ratio T1/T2 = 2; a larger ratio needs less Kc but softens the PD velocity loop's margin
  T2:      0.002      # constraint: lead pole 500 rad/s, 1/6 of the 1 kHz Nyquist frequency; 1/|M|min 1.28 at 1.5 ms, 1.88 at 3 ms
  Kv:      4.0        # constraint: PD velocity loop stable over the whole Jl range (spectral radius per 25 ms <= 0.997 at rated payload; Kv >= 8 is unstable unloaded)
  Ki:      2.0        # constraint: PI zero at 0.5 rad/s; at 2 rad/s the loop is unstable with the rated payload
  coulomb: 1.0        # estimate: ~1% of the limit
  q_min:   -2.9       # estimate: roll joint
  q_max:   2.9        # estimate: symmetric
  v_max:   3.0        # catalog: CSG-20 max input 6500 rpm / 100 = 6.8 rad/s, margin 55%
  tau_max: 120        # catalog: CSG-20 ratio 100 momentary peak ~150 N m
