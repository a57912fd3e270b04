# The controllers plan and train on the plant's own coefficients: the best any identification
# could give back, the reference row beside model=identified under plant=perturbed.
_target_: lbcx.identify.protocol.Oracle
name: oracle
