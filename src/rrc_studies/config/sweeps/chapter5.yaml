# The thesis's Chapter 5 question as a distribution: how much of each controller's advantage
# survives when the real arm differs from the model. `rrcsim sweep` reads it (docs/sweeps.md).
name: chapter5
description: >
  Ch. 5 robustness: the real torque-loop gains Kc within +/-20% of the drive file's (each joint
  drawn independently), Coulomb friction 0-2x the drive file's, the 12.2 kg beam on with the
  controllers' estimate of it within +/-25%; 16-bit resolvers and 12-bit DACs (the hardware case);
  the same drawn arm under all four controllers.
controllers: [pd, ect, ctcmf, ctdmf]
# hardware: Kc pattern, friction, resolvers, DACs; its Kc pattern and friction are replaced by the draws
base: hardware
repetitions: 5
samples: 500
seed: 1992
parameters:
  kc_factor: {uniform: {low: 0.8, high: 1.2}}            # "tuned by hand for each joint" (Ch. 5.2): +/-20%
  friction_scale: {uniform: {low: 0.0, high: 2.0}}       # the drive file's Coulomb friction is an estimate
  payload_mass_kg: [12.2]                                # the thesis's beam (Ch. 4.3.3)
  payload_estimate_error: {uniform: {low: -0.25, high: 0.25}}  # the thesis's under/over cases were -/+25%
