# Yesterday's weather at the same times of day (a building without a weather service).
_target_: lbcx.forecast.Persistence
name: persistence
