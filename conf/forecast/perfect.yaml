# What controllers are told of the weather ahead: the true inputs (the paper's assumption A.2).
_target_: lbcx.inputs.forecast.Perfect
name: perfect
