# @package _global_
# Forecast error, low: outdoor temperature off by 0.5 K and solar gains by 0.05 per square-root hour of lead.
defaults:
  - override /forecast: noisy
condition: noise_low
forecast:
  temp_k: 0.5
  solar_rel: 0.05
