"""Calibrate the ArduPlane tracking model against the recorded SITL flights and print the fit.

usage: python3 tools/calibrate_tracking.py [--autopilot px4] [FIXTURE.json ...]
           (default: tests/fixtures/sitl_flights/*.json; PX4: tests/fixtures/px4_flights/*.json)
       python3 tools/calibrate_tracking.py [--autopilot px4] --holdout   (the held-out table, nothing fitted)

PX4 (``--autopilot px4``, flights recorded by ``tools/record_px4_flights.py``): the NPFG model of
:mod:`gcsplan.flight._npfg` with the parameters each record reports; fitted are the SIH airframe's roll lag
``roll_time_constant_s`` and ``k_turn``, with the ground speed measured.

The firmware parameters come from each record (what the vehicle reported). Fitted are the model constants
of :mod:`gcsplan.flight.model` that no parameter gives: ``k_turn`` (course rate per g·tan(roll)/V),
``rate_lag_s`` (rate-loop lag) and ``eas2tas`` (EAS2TAS, whose square scales WP_RADIUS and loiter radii),
with the ground speed measured from the tracks after the join. The cost is the mean over flights of the
flown-vs-simulated track RMS after the join (coordinate search with golden sections, two sweeps). The
table compares the fitted constants with the defaults the product uses.

The held-out flights (``tests/fixtures/sitl_flights_holdout``, recorded by ``tools/record_sitl_fixtures.py
--flights``) are never fitted on: ``--holdout`` prints their table with the product's defaults (the test
``tests/test_tracking_model.py::test_model_predicts_a_held_out_flight`` bounds the same numbers, polygons included).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gcsplan.flight.model import TrackingModel, px4_model  # noqa: E402
from gcsplan.flight.record import SIM_DECIMATION, FlightRecord, compare, load_record, replay  # noqa: E402

BOUNDS = {"k_turn": (0.6, 0.9), "rate_lag_s": (0.0, 0.2), "eas2tas": (1.0, 1.05)}
PX4_BOUNDS = {"k_turn": (0.85, 1.2), "roll_time_constant_s": (0.05, 1.2)}


def measured_ground_speed(records: Sequence[FlightRecord]) -> float:
    """Median ground speed after the join over all records (zero wind)."""
    gs = np.concatenate([np.hypot(r.vx_m_s[r.join_index:], r.vy_m_s[r.join_index:]) for r in records])
    return float(np.median(gs))


def cost(records: Sequence[FlightRecord], model: TrackingModel) -> float:
    """Mean track RMS (m) of the records replayed with ``model`` (each with its own firmware parameters)."""
    return float(np.mean([compare(r, r.model(model)).rms_m for r in records]))


def golden(f: Callable[[float], float], lo: float, hi: float, iters: int = 10) -> float:
    """Minimiser of a unimodal ``f`` on [lo, hi]."""
    g = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def fit(records: Sequence[FlightRecord], start: TrackingModel, bounds: dict[str, tuple[float, float]] = BOUNDS
        ) -> TrackingModel:
    """Coordinate search over ``bounds`` (two sweeps)."""
    model = start
    for _ in range(2):
        for name, (lo, hi) in bounds.items():
            best = golden(lambda v, n=name, m=model: cost(records, replace(m, **{n: v})), lo, hi)
            model = replace(model, **{name: best})
    return model


def table(records: Sequence[FlightRecord], model: TrackingModel) -> str:
    rows = ["| flight | RMS m | max m | flown min clr m | predicted m | Δ m |", "|---|---|---|---|---|---|"]
    for r in records:
        c = compare(r, r.model(model))
        clr = (f"{c.flown_min_clearance_m:.2f} | {c.simulated_min_clearance_m:.2f} | {c.clearance_error_m:+.2f}"
               if math.isfinite(c.flown_min_clearance_m) else " |  | ")
        rows.append(f"| {r.name} | {c.rms_m:.2f} | {c.max_m:.2f} | {clr} |")
    return "\n".join(rows)


def table_px4(records: Sequence[FlightRecord], model: TrackingModel) -> str:
    """The PX4 table: track RMS, and the flown minimum clearance beside the simulated and the expected one."""
    from gcsplan.flight.noise import noisy_minimum

    rows = ["| flight | zones | RMS m | max m | flown min clr m | simulated m | expected with track noise m (5 %) | "
            "flown - expected m |", "|---|---|---|---|---|---|---|---|"]
    for r in records:
        m = r.model(model)
        c = compare(r, m)
        sim = replay(r, m)
        noise = m.track_noise
        assert noise is not None
        e = noisy_minimum(sim.track_xy_m, sim.yaw_rad, sim.time_step_s, r.zones, noise=noise)
        rows.append(f"| {r.name} | {r.zones.shape[0]} | {c.rms_m:.2f} | {c.max_m:.2f} | "
                    f"{c.flown_min_clearance_m:.2f} | {c.simulated_min_clearance_m:.2f} | "
                    f"{e.expected_m:.2f} ({e.p05_m:.2f}) | "
                    f"{c.flown_min_clearance_m - e.expected_m:+.2f} |")
    return "\n".join(rows)


def lateral_offsets(rec: FlightRecord, model: TrackingModel) -> np.ndarray:
    """Signed offset (left positive) of each flown point after the join from the nearest replayed point."""
    sim = replay(rec, model)
    k = rec.join_index
    s_xy, s_yaw = sim.track_xy_m[::SIM_DECIMATION], sim.yaw_rad[::SIM_DECIMATION]
    out = np.empty(rec.x_m.shape[0] - k)
    j0 = 0
    for i, (x, y) in enumerate(zip(rec.x_m[k:], rec.y_m[k:], strict=True)):
        lo, hi = max(0, j0 - 400), min(s_xy.shape[0], j0 + 800)
        q = lo + int(np.argmin((s_xy[lo:hi, 0] - x) ** 2 + (s_xy[lo:hi, 1] - y) ** 2))
        j0 = q
        out[i] = -(x - s_xy[q, 0]) * math.sin(s_yaw[q]) + (y - s_xy[q, 1]) * math.cos(s_yaw[q])
    return out


def track_noise(records: Sequence[FlightRecord], model: TrackingModel) -> tuple[float, float]:
    """(standard deviation m, Gaussian correlation time s) of the lateral offsets, pooled over the records."""
    offs = [lateral_offsets(r, r.model(model)) for r in records]
    sd = float(np.sqrt(np.mean(np.concatenate([o - o.mean() for o in offs]) ** 2)))
    dt = float(np.median(np.diff(records[0].t_s)))
    lags = np.arange(1, int(8.0 / dt) + 1)
    rho = np.array([np.mean([np.corrcoef(o[:-g], o[g:])[0, 1] for o in offs]) for g in lags])
    taus = np.linspace(1.0, 10.0, 181)
    err = [float(np.sum((rho - np.exp(-((lags * dt) / t) ** 2)) ** 2)) for t in taus]
    return sd, float(taus[int(np.argmin(err))])


def main_px4(argv: Sequence[str]) -> int:
    """The PX4 calibration (module docstring)."""
    fixtures = ROOT / "tests" / "fixtures"
    default = px4_model()
    if list(argv) == ["--holdout"]:
        held = [load_record(p) for p in sorted((fixtures / "px4_flights_holdout").glob("*.json"))]
        print(f"{len(held)} held-out PX4 flights, the product's PX4 defaults:")
        print(table_px4(held, default))
        return 0
    paths = [Path(a) for a in argv] or sorted((fixtures / "px4_flights").glob("*.json"))
    records = [load_record(p) for p in paths]
    t0 = time.perf_counter()
    v = measured_ground_speed(records)
    start = replace(default, speed_m_s=v)
    print(f"{len(records)} PX4 flights; ground speed after the join (median) {v:.2f} m/s "
          f"(default {default.speed_m_s:.2f} m/s)")
    print(f"defaults: k_turn {default.k_turn:.3f}, roll lag {default.roll_time_constant_s:.3f} s "
          f"-> mean RMS {cost(records, start):.3f} m")
    fitted = fit(records, start, PX4_BOUNDS)
    print(f"fitted:   k_turn {fitted.k_turn:.3f}, roll lag {fitted.roll_time_constant_s:.3f} s -> mean RMS "
          f"{cost(records, fitted):.3f} m ({time.perf_counter() - t0:.1f} s)")
    sd, tau = track_noise(records, fitted)
    print(f"track noise about the fitted model: sd {sd:.3f} m, correlation exp(-(t/{tau:.2f} s)^2) "
          f"(defaults {default.noise_sd_m:g} m, {default.noise_correlation_s:g} s)")
    print()
    print("with the product's PX4 defaults:")
    print(table_px4(records, default))
    return 0


def main(argv: Sequence[str]) -> int:
    if list(argv[:2]) == ["--autopilot", "px4"]:
        return main_px4(argv[2:])
    if list(argv) == ["--holdout"]:
        held = [load_record(p) for p in sorted((ROOT / "tests" / "fixtures" / "sitl_flights_holdout").glob("*.json"))]
        print(f"{len(held)} held-out flights, the product's defaults (TrackingModel()), circles only:")
        print(table(held, TrackingModel()))
        return 0
    paths = [Path(a) for a in argv] or sorted((ROOT / "tests" / "fixtures" / "sitl_flights").glob("*.json"))
    records = [load_record(p) for p in paths]
    t0 = time.perf_counter()
    v = measured_ground_speed(records)
    default = TrackingModel()
    start = replace(default, speed_m_s=v)
    print(f"{len(records)} flights; ground speed after the join (median) {v:.2f} m/s "
          f"(default {default.speed_m_s:.2f} m/s)")
    print(f"defaults: k_turn {default.k_turn:.3f}, rate_lag_s {default.rate_lag_s:.3f}, eas2tas {default.eas2tas:.4f} "
          f"-> mean RMS {cost(records, start):.3f} m")
    fitted = fit(records, start)
    print(f"fitted:   k_turn {fitted.k_turn:.3f}, rate_lag_s {fitted.rate_lag_s:.3f}, eas2tas {fitted.eas2tas:.4f} "
          f"(EAS2TAS² {fitted.eas2tas_sq:.3f}) -> mean RMS {cost(records, fitted):.3f} m "
          f"({time.perf_counter() - t0:.1f} s)")
    print()
    print("with the product's defaults (TrackingModel()):")
    print(table(records, default))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
