# A small fixed-wing UAV (150 m minimum turn radius, 22 m/s) that takes off from a strip east of Zurich,
# flies out past a wood and a farm and lands back on a second strip, westbound, with a mast and a farm
# beside the final approach (docs/landing.md). The planner's goal is the final-approach fix (FAF), 800 m
# before the touchdown; the approach descends from 39 m at 4.5 deg (the default glide slope), the route
# descends to it from the 80 m cruise within 80 % of the 5 m/s sink limit.
name: uav-landing
description: Small UAV from take-off to touchdown, zones beside the final approach and the go-around
start: {lat_deg: 47.3977419, lon_deg: 8.5455938, heading_deg: 90}
landing: {lat_deg: 47.3979, lon_deg: 8.5760, heading_deg: 270, approach_length_m: 800}
altitude_m: 80
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 22, max_climb_rate_m_s: 5, max_sink_rate_m_s: 5}
safety_margin_m: 50
no_fly_zones:
  - {name: north-wood, lat_deg: 47.4010, lon_deg: 8.5590, radius_m: 180}
  - {name: south-farm, lat_deg: 47.3945, lon_deg: 8.5640, radius_m: 150}
  - {name: approach-mast, lat_deg: 47.4013, lon_deg: 8.5840, radius_m: 80}
  - {name: approach-farm, lat_deg: 47.3940, lon_deg: 8.5820, radius_m: 120}
export:
  takeoff: true
  home_altitude_amsl_m: 400
