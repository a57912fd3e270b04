# A hotter climate: pvlib's TMY2 file of Miami FL.
defaults:
  - greensboro
  - _self_
name: miami
tmy_file: 12839.tm2
