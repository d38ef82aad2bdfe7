# A gain grid for the computed-torque family (kp in 1/s^2, kd in 1/s; Table 4.1 has 200 and 20)
# on the Chapter 5 hardware arm with the beam, 40 and 100 Hz. PD's kp is in 1/s: give it an entry
# of its own (kp: [{controllers: [pd], grid: [...]}, {controllers: [ect, ...], grid: [...]}]).
name: gains
description: kp x kd x command rate for ECT, CTCMF and CTDMF on the hardware arm with the beam.
controllers: [ect, ctcmf, ctdmf]
base: hardware_payload
repetitions: 5
samples: 1          # one arm: the grid alone (raise it to draw arms from the uncertainties below)
seed: 7
parameters:
  kp: {controllers: [ect, ctcmf, ctdmf], grid: [100, 200, 400]}
  kd: {controllers: [ect, ctcmf, ctdmf], grid: [10, 20, 40]}
  command_rate_hz: [40, 100]
