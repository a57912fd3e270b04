# @package _global_
# Forecast error, mid: outdoor temperature off by 1.0 K and solar gains by 0.1 per square-root hour of lead.
defaults:
  - override /forecast: noisy
condition: noise_mid
forecast:
  temp_k: 1.0
  solar_rel: 0.1
