# Replay an action schedule: CSV with date (YYYY-MM-DD), step (0..287), m_1..m_5, T_supply.
defaults:
  - /trainer@_global_.trainer: none
_target_: lbcx.controllers.replay.Replay
name: replay
path: ???
# Values outside the action box (building.params.u_min..u_max) refuse the file, naming the first one;
# true lets them through for the plant to clip, with a warning saying how many.
allow_clip: false
