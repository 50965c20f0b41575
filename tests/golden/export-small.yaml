# Golden mission of the export tests (tests/test_export.py, tools/regen_golden.py).
# The trajectory is the shortest Dubins path from start to goal (not a search result), so the
# golden files depend only on the export stage.
name: export-small
start: {lat_deg: 47.3977, lon_deg: 8.5456, heading_deg: 90}
goal: {lat_deg: 47.4012, lon_deg: 8.5530, heading_deg: 10}
altitude_m: 100
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 20}
safety_margin_m: 30
no_fly_zones:
  - {name: tower, lat_deg: 47.3962, lon_deg: 8.5520, radius_m: 120}
  - {name: mast, lat_deg: 47.4040, lon_deg: 8.5465, radius_m: 80}
export:
  home_altitude_amsl_m: 488
