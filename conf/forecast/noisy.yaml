# Forecast errors that grow with lead time (a random walk in the lead): outdoor temperature off by
# temp_k K and solar gains by a fraction solar_rel, each per square-root hour of lead; one
# realisation per (seed, day, issue step), the same for every controller.  The plant and OPT see
# the true inputs, so rel_error_vs_opt is the regret against perfect information.
_target_: lbcx.inputs.forecast.Noisy
name: noisy
temp_k: 0.5
solar_rel: 0.1
seed: 0
