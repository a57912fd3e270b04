# The five-zone DOE reference small office.
# ROM (A, B, C, mean_output, neighbours, COP, fan coefficients) comes from the
# published models.p; the values below are the paper's Table 1 and section 5.1.
# A YAML or JSON model file with the same keys (what `python -m lbcx.cli.identify` writes) in
# place of models.p; null: the published model.
model: null
params:
  # Action box [m_1..m_5 (kg/s), T_supply (C)], paper Table 1.
  u_min: [0.22, 0.22, 0.22, 0.22, 0.32, 10.0]
  u_max: [2.2, 2.2, 2.2, 2.2, 3.2, 16.0]
  # mu of eq. (3).
  comfort_penalty: 10.0
  # Initial zone temperatures at 00:00 (C).
  T_init: [26.0, 26.0, 26.0, 26.0, 26.0]

# Exogenous heat gains generated from a pvlib-shipped TMY file (see data/README.md).
# Sources: DOE Commercial Reference Buildings, small office, new construction
# (Deru et al. 2011, NREL/TP-5500-46861) and its EnergyPlus model; ASHRAE 90.1-2004.
gains:
  # The weather file itself is chosen by the data group (conf/data/).
  year: 2020
  # Perimeter zones 1-4 face south, east, north, west (degrees from north).
  facade_azimuth: [180.0, 90.0, 0.0, 270.0]
  # 27.69 m x 18.46 m footprint (511 m2, aspect ratio 1.5), one floor 3.05 m high.
  facade_length_m: [27.69, 18.46, 27.69, 18.46]
  wall_height_m: 3.05
  # Window-to-wall ratio 21.2 % on every facade (reference small office).
  window_to_wall: 0.212
  # SHGC of vertical glazing, ASHRAE 90.1-2004 Table 5.5-4, climate zone 4.
  shgc: 0.39
  albedo: 0.2
  # Zone floor areas of the reference EnergyPlus model (Perimeter_ZN_1..4, Core_ZN), m2.
  zone_area_m2: [113.45, 67.30, 113.45, 67.30, 149.66]
  # 5.38 people per 100 m2, 120 W/person of which 60 % sensible.
  people_per_m2: 0.0538
  sensible_w_per_person: 72.0
  # Lighting power density 10.76 W/m2 (1.0 W/ft2, 90.1-2004 office) and plug loads 10.76 W/m2.
  lighting_w_per_m2: 10.76
  plug_w_per_m2: 10.76
  # Weekday hourly fractions (ASHRAE 90.1 User's Manual office schedules), hours 0..23;
  # used on every day because the comfort band is the same on every day.
  occupancy_schedule: [0, 0, 0, 0, 0, 0, 0.1, 0.2, 0.95, 0.95, 0.95, 0.95, 0.5, 0.95, 0.95, 0.95, 0.95, 0.3, 0.1, 0.1, 0.1, 0.1, 0.05, 0.05]
  lighting_schedule: [0.05, 0.05, 0.05, 0.05, 0.05, 0.1, 0.1, 0.3, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.5, 0.3, 0.3, 0.2, 0.2, 0.1, 0.05]
  plug_schedule: [0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.9, 0.9, 0.9, 0.9, 0.8, 0.9, 0.9, 0.9, 0.9, 0.5, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4]
  # No scaling: the cited values already give a binding comfort problem (data/README.md).
  gain_scale: 1.0
