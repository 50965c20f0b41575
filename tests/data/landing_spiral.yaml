# A landing whose descent needs NAV_LOITER_TO_ALT's spiral (tests/test_landing_asflown.py, docs/landing.md):
# the final-approach fix is 300 m past the climb-out end on the same eastbound line, so the 100 m cruise
# cannot descend to the 23.6 m approach altitude on the route within 80 % of the 5 m/s sink limit.
name: landing-spiral
description: Take-off eastbound, a spiral at the final-approach fix, a landing straight ahead
start: {lat_deg: 47.3979, lon_deg: 8.5500, heading_deg: 90}
landing: {lat_deg: 47.3979, lon_deg: 8.5669, heading_deg: 90, approach_length_m: 600}
altitude_m: 100
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 22, max_climb_rate_m_s: 5, max_sink_rate_m_s: 5}
safety_margin_m: 50
no_fly_zones:
  - {name: north-shed, lat_deg: 47.4030, lon_deg: 8.5600, radius_m: 60}
export:
  takeoff: true
  home_altitude_amsl_m: 400
