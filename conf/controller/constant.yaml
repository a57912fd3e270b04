# Constant action every step: min_power, max_cooling, or [m_1..m_5, T_supply].
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.constant.Constant
name: constant
action: min_power
