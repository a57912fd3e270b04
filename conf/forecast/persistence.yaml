# Yesterday's weather at the same times of day (a building without a weather service).
_target_: lbcx.inputs.forecast.Persistence
name: persistence
