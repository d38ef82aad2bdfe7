# The findings of SPEC section 8 that do not fully hold on our arm (`rrcsim reproduce`: 4 of 18
# do not hold, 3 hold in direction but not in size), each tested on many plausible arms: the unknowns the thesis does not state (the drive parameters
# are proprietary, Ch. 3.3.1) drawn within the ranges below, every drawn arm known to the
# controllers as in the thesis's simulation (Ch. 4). `rrcsim reproduce --robustness` runs it
# (docs/findings.md); each arm runs only the (controller, case) pairs its findings
# compare (rrc_studies.findings.COMPARISONS).
name: findings
description: >
  Robustness of the findings that do not fully hold: motor inertias (joints 2-7), the wrist
  drives' stiffness, Coulomb friction, the path speed and ECT's motor-inertia feed-forward, and
  on the Chapter 5 hardware runs the real arm's Kc and friction, drawn uniformly within
  plausible ranges; each arm's share of findings that hold.
findings:
  - "100 Hz: CTDMF about unchanged"
  - "Payload: ECT about unchanged"
  - "Payload: CTCMF degrades strongly, most in orientation"
  - "Dropping q_d'' changes little (within +/-50%)"
  # hold in direction, not in size
  - "100 Hz: ECT improves by 60-90% on every measure"
  - "Hardware: ECT beats PD by 40-80% in translation and cornering"
  - "Hardware with payload: ECT beats PD by 15-85% on every measure"
base: baseline
repetitions: 5
samples: 24
seed: 24
parameters:
  # Jm, joints 2-7: drives.yaml's values follow our design rule (every joint at joint 1's locked-
  # link drive frequency, 154 rad/s), not a datum; servo motors of one torque class span about
  # 2x either way in rotor inertia (low- and medium-inertia lines). Joint 1's is fixed by the
  # thesis's Eq. 3.12 poles (-12 +/- j154 rad/s). Every scheme is stable on every joint over
  # 0.5-2x (rrcsim analyze's stability map: worst spectral radius <= 0.9986; CTCMF's small-gain
  # 1/|M| >= 1.137).
  jm_factor: {uniform: {low: 0.5, high: 2.0}, joints: [2, 3, 4, 5, 6, 7]}
  # The wrist drives' stiffness (Kf, Bf with it): a harmonic drive in series with a torque
  # transducer of unknown stiffness (drives.yaml). The range is where the thesis's facts hold:
  # joints 5-6 above 1.1x fail CTCMF's small-gain test (1/|M| 1.04 at 1.1x, 0.95 at 1.2x; the
  # thesis ran CTCMF with the payload, so its arm passed); joint 7 below 0.8x makes the PD
  # velocity loop unstable with the rated payload (radius 1.10 at 0.6x), above 1.5x fails the
  # small-gain test (1.04 at 1.5x; Fig. 3.19 shows it passing). Lower ends at 0.6x: a softer
  # transducer than the estimate (joints 5-6: 7200 N m/rad, 0.23x the CSG-25's own stiffness).
  kf_factor:
    - {uniform: {low: 0.6, high: 1.1}, joints: [5, 6]}
    - {uniform: {low: 0.8, high: 1.5}, joints: [7]}
  # Coulomb friction at the gear outputs, x the drive file's (~1-2% of each limit, an estimate):
  # the thesis's simulation does not say whether it had any; 0 (ours) to 1x, unknown to the
  # controllers (their Q^ has none): the pessimistic side. The hardware runs (Ch. 5) are the real
  # arm, which has friction ("friction dominates the dynamics of the last joints", Sec. 5.2.1) of
  # unknown size ("no effort was made ... to verify the frictional model", its "fidelity is
  # therefore unknown"): 0-2x the drive file's estimate (chapter5.yaml's range), replacing the
  # hardware case's 1x; the first entry (no `cases`) is every other run's.
  friction_scale:
    - {uniform: {low: 0.0, high: 1.0}}
    - {uniform: {low: 0.0, high: 2.0}, cases: [hardware, hardware_payload]}
  # The real arm's torque-loop gain Kc / the drive file's, per joint, the hardware runs only (the
  # controllers keep the nominal Kc): "tuned by hand for each individual RRC arm, and therefore,
  # the actual value for the arm is different from the nominal one" (Sec. 5.3); +/-20%
  # (chapter5.yaml's range), replacing the hardware case's fixed +/-10-15% pattern. The
  # simulation runs keep Kc exact (Ch. 4: the plant known to the controllers).
  kc_factor: {uniform: {low: 0.8, high: 1.2}, cases: [hardware, hardware_payload]}
  # Stated: 0.25 m/s, the fastest within the real arm's velocity limits (Ch. 4.2). Varied below
  # it (0.2-0.25) to show how much each finding depends on the path's demands (the corner's
  # velocity step and q_d'' scale with it); not an unknown.
  path_speed_m_s: {uniform: {low: 0.2, high: 0.25}}
  # ECT's motor-inertia feed-forward N Jm/Kc (Eq. 3.57): the controllers' Jm / the arm's - 1.
  # The reflected motor-side inertia (rotor, tachometer, brake, wave generator) is a data-sheet
  # sum the thesis does not give: +/-30%. ECT's runs only (in CTCMF's and CTDMF's it would be a
  # torque-loop design error, which the thesis's simulation did not have).
  motor_inertia_estimate_error: {uniform: {low: -0.3, high: 0.3}, controllers: [ect]}
