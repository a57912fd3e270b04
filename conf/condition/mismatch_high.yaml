# @package _global_
# Plant mismatch, high: the simulated building's dynamics off by 0.1 and its heat-gain coupling by 0.2
# (relative standard deviations); controllers keep the model, OPT plans on the plant.
defaults:
  - override /plant: perturbed
condition: mismatch_high
plant:
  dynamics: 0.1
  gains: 0.2
