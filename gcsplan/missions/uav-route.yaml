# A small fixed-wing UAV (150 m minimum turn radius, 22 m/s) flying an inspection route north of Zurich:
# start -> via[0] (heading chosen by the planner) -> via[1] (heading 90, passed within 40 m) -> goal.
# The airfield is typed in here; the other zones come from files next to this one (zones_from):
# a GeoJSON drawn in a map tool and an OpenAir airspace file whose TMA (FL100-FL195) is left out.
name: uav-route
description: Inspection route with via points around an airfield; zones from GeoJSON and OpenAir files
start: {lat_deg: 47.4700, lon_deg: 8.4200, heading_deg: 45}
goal: {lat_deg: 47.4950, lon_deg: 8.5150, heading_deg: 90}
via:
  - {lat_deg: 47.4990, lon_deg: 8.4500}
  - {lat_deg: 47.4660, lon_deg: 8.4800, heading_deg: 90, pass_within_m: 40}
altitude_m: 120
aircraft: {min_turn_radius_m: 150, cruise_speed_m_s: 22}
safety_margin_m: 50
no_fly_zones:
  - {name: airfield-approach, lat_deg: 47.4830, lon_deg: 8.4600, radius_m: 900}
zones_from: [uav-route-zones.geojson, uav-route-airspace.txt]
export: {home_altitude_amsl_m: 420}
