# The controllers plan and train on the building's published model (the paper's setting).
_target_: lbcx.identify.protocol.Exact
name: exact
