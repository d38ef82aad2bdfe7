# chapter5.yaml's arms with the thesis's next step (issue 14): before its ISO runs, each sampled
# arm is identified from its own excitation run (ECT, rrcsim identify in memory), and the
# controllers use the identified Kc and friction. Compare its table with chapter5's: the same
# seed draws the same arms.
name: chapter5_identified
description: >
  Ch. 5 robustness with the model identified on each sampled arm: Kc within +/-20%, friction
  0-2x, the beam with a +/-25% estimate, hardware resolvers and DACs; identify, then re-run.
controllers: [pd, ect, ctcmf, ctdmf]
base: hardware
repetitions: 5
samples: 500
seed: 1992
identify: true
parameters:
  kc_factor: {uniform: {low: 0.8, high: 1.2}}
  friction_scale: {uniform: {low: 0.0, high: 2.0}}
  payload_mass_kg: [12.2]
  payload_estimate_error: {uniform: {low: -0.25, high: 0.25}}
