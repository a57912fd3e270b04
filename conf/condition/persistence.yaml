# @package _global_
# Forecast: yesterday's weather at the same hours.
defaults:
  - override /forecast: persistence
condition: persistence
