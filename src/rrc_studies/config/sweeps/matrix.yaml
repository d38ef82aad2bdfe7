# The thesis's test matrix (Chapters 4-5): every controller on every named case, the nominal arm
# (nothing drawn: one sample). `rrcsim reproduce` runs it on the sweep's path (Dask or, with
# --jobs 1, in its own process; the runs as lanes) into DIR/runs.parquet, then judges the
# findings of SPEC section 8 on it (rrc_studies.findings) and writes the report
# (docs/findings.md). `--repetitions` overrides `repetitions`.
name: matrix
description: >
  Every controller (PD, ECT, CTCMF, CTDMF) on every case of the thesis's Chapter 4-5 test matrix:
  Table 4.1 at 40 and 100 Hz, the beam known, under- and over-estimated, without q_d'' (and q_d'),
  the Chapter 5 hardware arm without and with the beam.
controllers: [pd, ect, ctcmf, ctdmf]
cases: [baseline, rate100, payload, payload_under, payload_over, no_acc, no_acc_vel, hardware,
  hardware_payload]
repetitions: 5
samples: 1
seed: 0
