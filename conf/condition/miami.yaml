# @package _global_
# Climate shift: trained and validated in Greensboro (July), tested in Miami (August).
defaults:
  - /data@test_data: miami
condition: miami
