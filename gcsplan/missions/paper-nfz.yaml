# The scenario of the paper (section 4.1, Table 1): fly from A to B around four circular no-fly zones.
#
# Headings: the paper gives 160 deg and 170 deg in its own convention (east = 0, counter-clockwise,
# measured in the projected plane). As compass courses (north = 0, clockwise) those are
#   start: 90 - 160 = -70  -> 290 deg,   goal: 90 - 170 = -80 -> 280 deg.
# The paper applies them in the local plane, so this file says heading_reference: grid. With the
# default (true headings) the goal course would be corrected by the meridian convergence at B (-3.63 deg).
name: paper-nfz
description: Paper section 4 scenario (weighted kinematic A* with Dubins terminal connection)
heading_reference: grid
start: {lat_deg: 36.82, lon_deg: 93.70, heading_deg: 290}
goal: {lat_deg: 37.59, lon_deg: 87.71, heading_deg: 280}
altitude_m: 10000
aircraft: {min_turn_radius_m: 90000, cruise_speed_m_s: 1870}
safety_margin_m: 5000
earth_radius_m: 6371000
no_fly_zones:
  - {name: NFZ-1, lat_deg: 36.8511, lon_deg: 92.5366, radius_m: 30000}
  - {name: NFZ-2, lat_deg: 37.6011, lon_deg: 91.5380, radius_m: 50000}
  - {name: NFZ-3, lat_deg: 37.2652, lon_deg: 89.7141, radius_m: 40000}
  - {name: NFZ-4, lat_deg: 36.8618, lon_deg: 91.1738, radius_m: 15000}
# Every section 4.1 setting, here at the paper's values (the defaults, scaled from the 90 km radius).
planner:
  primitive_length_m: 12000
  cell_m: 5000
  n_headings: 72
  collision_step_m: 800
  output_step_m: 2000
  heuristic_weight: 1.25
  connect_distance_m: 180000
  node_limit: 500000
  region_margin_m: 120000
