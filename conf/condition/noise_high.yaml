# @package _global_
# Forecast error, high: outdoor temperature off by 2.0 K and solar gains by 0.2 per square-root hour of lead.
defaults:
  - override /forecast: noisy
condition: noise_high
forecast:
  temp_k: 2.0
  solar_rel: 0.2
