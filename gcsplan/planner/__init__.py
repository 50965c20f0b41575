"""The planner: a Cartesian plane in metres; it never sees latitude, longitude, YAML or MAVLink."""

from gcsplan.planner._numba_blas import defer_blas_probe

defer_blas_probe()
