# A long corridor for a medium fixed-wing UAV (400 m minimum turn radius, 30 m/s): 60 km east of
# Perth through 24 restricted areas (parks, towns, a quarry and a water reserve, sized 300 m to 1.5 km).
# True headings; no planner block: every length-like setting scales from the 400 m turn radius.
name: corridor-24
description: 60 km corridor with 24 no-fly zones for a 400 m turn radius UAV
start: {lat_deg: -31.95000, lon_deg: 115.86000, heading_deg: 80}
goal: {lat_deg: -31.93043, lon_deg: 116.49580, heading_deg: 75}
altitude_m: 300
aircraft: {min_turn_radius_m: 400, cruise_speed_m_s: 30}
safety_margin_m: 150
no_fly_zones:
  - {name: Z01, lat_deg: -31.89226, lon_deg: 116.24667, radius_m: 800}
  - {name: Z02, lat_deg: -31.97865, lon_deg: 116.02657, radius_m: 1200}
  - {name: Z03, lat_deg: -32.02011, lon_deg: 116.38425, radius_m: 800}
  - {name: Z04, lat_deg: -31.95370, lon_deg: 116.34171, radius_m: 1500}
  - {name: Z05, lat_deg: -31.98171, lon_deg: 116.06948, radius_m: 1200}
  - {name: Z06, lat_deg: -31.94902, lon_deg: 116.14769, radius_m: 500}
  - {name: Z07, lat_deg: -31.87823, lon_deg: 116.20718, radius_m: 1500}
  - {name: Z08, lat_deg: -32.01679, lon_deg: 115.92666, radius_m: 1200}
  - {name: Z09, lat_deg: -31.95445, lon_deg: 116.18619, radius_m: 1500}
  - {name: Z10, lat_deg: -31.94738, lon_deg: 116.24918, radius_m: 1500}
  - {name: Z11, lat_deg: -31.92228, lon_deg: 116.00839, radius_m: 300}
  - {name: Z12, lat_deg: -31.99874, lon_deg: 116.36013, radius_m: 300}
  - {name: Z13, lat_deg: -31.89513, lon_deg: 116.04977, radius_m: 300}
  - {name: Z14, lat_deg: -32.00798, lon_deg: 116.31150, radius_m: 500}
  - {name: Z15, lat_deg: -31.93564, lon_deg: 116.10146, radius_m: 300}
  - {name: Z16, lat_deg: -31.97521, lon_deg: 116.11610, radius_m: 300}
  - {name: Z17, lat_deg: -31.90442, lon_deg: 115.98511, radius_m: 800}
  - {name: Z18, lat_deg: -31.93572, lon_deg: 116.44173, radius_m: 500}
  - {name: Z19, lat_deg: -31.95853, lon_deg: 115.98551, radius_m: 1200}
  - {name: Z20, lat_deg: -31.98971, lon_deg: 116.43606, radius_m: 300}
  - {name: Z21, lat_deg: -31.97805, lon_deg: 116.27276, radius_m: 800}
  - {name: Z22, lat_deg: -31.88497, lon_deg: 116.36779, radius_m: 1200}
  - {name: Z23, lat_deg: -32.00052, lon_deg: 116.21659, radius_m: 1500}
  - {name: Z24, lat_deg: -31.88834, lon_deg: 116.00837, radius_m: 500}
