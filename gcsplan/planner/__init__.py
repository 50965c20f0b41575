"""The planner: a Cartesian plane in metres; it never sees latitude, longitude, YAML or MAVLink."""
