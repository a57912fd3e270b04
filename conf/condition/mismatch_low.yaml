# @package _global_
# Plant mismatch, low: the simulated building's dynamics off by 0.02 and its heat-gain coupling by 0.05
# (relative standard deviations); controllers keep the model, OPT plans on the plant.
defaults:
  - override /plant: perturbed
condition: mismatch_low
plant:
  dynamics: 0.02
  gains: 0.05
