# The building's own controls as shipped (plant=energyplus): the baseline a real building has today.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.native.Native
name: native
