# @package _global_
# Plant mismatch, mid: the simulated building's dynamics off by 0.05 and its heat-gain coupling by 0.1
# (relative standard deviations); controllers keep the model, OPT plans on the plant.
defaults:
  - override /plant: perturbed
condition: mismatch_mid
plant:
  dynamics: 0.05
  gains: 0.1
