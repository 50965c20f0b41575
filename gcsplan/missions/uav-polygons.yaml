# A small fixed-wing UAV (150 m minimum turn radius, 22 m/s) crossing Duebendorf airfield east of
# Zurich: the airfield boundary (a 2.6 km x 0.76 km rectangle along the runway) and an L-shaped
# restricted area north-east of it are polygonal no-fly zones; a radio mast is a circle.
# Polygon vertices are [lat_deg, lon_deg]; edges are straight lines in the mission's local
# (azimuthal equidistant) plane. Either vertex order is accepted.
name: uav-polygons
description: Small UAV around an airfield boundary polygon and an L-shaped restricted area
start: {lat_deg: 47.3900, lon_deg: 8.6050, heading_deg: 60}
goal: {lat_deg: 47.4060, lon_deg: 8.6950, heading_deg: 90}
altitude_m: 120
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 22}
safety_margin_m: 50
no_fly_zones:
  - name: airfield-boundary
    vertices: [[47.39872, 8.62903], [47.39267, 8.66236], [47.39928, 8.66497], [47.40533, 8.63164]]
  - name: restricted-L
    vertices: [[47.40889, 8.66691], [47.40889, 8.67620], [47.41114, 8.67620], [47.41114, 8.67022],
               [47.41474, 8.67022], [47.41474, 8.66691]]
  - {name: mast, lat_deg: 47.3880, lon_deg: 8.6700, radius_m: 100}
