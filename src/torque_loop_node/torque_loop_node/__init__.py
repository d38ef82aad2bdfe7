"""RRC torque-loop transfer functions, pole-placement designs and the 1 kHz discrete
model-following loop (CTDMF)."""
