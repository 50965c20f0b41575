# A small fixed-wing UAV (150 m minimum turn radius, 22 m/s) crossing the country north of Zurich,
# avoiding the approach area of an airfield, two radio masts, a hospital helipad and a prison.
# Headings are true headings (the default heading_reference: true). No planner block: every
# length-like planner setting scales from the 150 m turn radius (primitive 20 m, cell 8.3 m, ...).
name: uav-airfield
description: Small UAV around an airfield, masts and a helipad (true headings, scaled planner defaults)
start: {lat_deg: 47.4700, lon_deg: 8.4200, heading_deg: 45}
goal: {lat_deg: 47.4950, lon_deg: 8.5150, heading_deg: 90}
altitude_m: 120
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 22}
safety_margin_m: 50
no_fly_zones:
  - {name: airfield-approach, lat_deg: 47.4830, lon_deg: 8.4600, radius_m: 900}
  - {name: mast-north, lat_deg: 47.4985, lon_deg: 8.4550, radius_m: 120}
  - {name: mast-east, lat_deg: 47.4810, lon_deg: 8.4880, radius_m: 120}
  - {name: helipad, lat_deg: 47.4925, lon_deg: 8.4960, radius_m: 300}
  - {name: prison, lat_deg: 47.4760, lon_deg: 8.5040, radius_m: 250}
