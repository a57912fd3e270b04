# The simulated building is the model the controllers plan and train with.
_target_: lbcx.plants.rom.Nominal
name: nominal
