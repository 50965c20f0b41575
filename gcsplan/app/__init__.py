"""Orchestration, the layer under the command line: each module joins the stages for one job.

* :mod:`~gcsplan.app.solve` - the planning core: problem, search, verification, metrics.
* :mod:`~gcsplan.app.route` - a route through via points, leg by leg.
* :mod:`~gcsplan.app.pipeline` - ``plan`` and ``plan_and_export`` (what ``gcsplan plan`` writes).
* :mod:`~gcsplan.app.repair` - repair of a QGroundControl plan.
* :mod:`~gcsplan.app.fly` - ``gcsplan fly``: a mission flown in ArduPlane SITL and scored.
* :mod:`~gcsplan.app.batch` - many missions, one summary.
"""
