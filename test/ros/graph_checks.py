"""What the graph-vs-engine tests share: a road that moves the truck from its first step, and a comparison
of two run records that covers every signal, bit for bit, and says where they first differ.

convex10's obstacle is 5 m ahead of the front axle: a run shorter than 1.8 s never reaches it, and its
record is a constant row (HPS) or leakage creep of about 1e-9 A (DCC, M-PID), which a broken graph could
match as well as a working one. ``rough_road`` is an ISO 8608 class C road without fade-in that starts
behind the rear axle, so every wheel is on it from step 0; ``assert_moves`` makes a test fail on a record
that does not move, so no comparison can pass on a constant record.
"""
from __future__ import annotations

import numpy as np

from vehicle_dcc.model.road import IsoRandomRoad, RoadSpec
from vehicle_dcc.model.scenarios import Scenario

ROUGH_SPEED_M_S = 30.0 / 3.6
# Behind the rear axle of every built-in layout (the 3-axle truck's is at -4.6 m, the 6-axle's at -8.25 m).
ROUGH_START_M = -10.0

# What "moves" means here, against a road that does not: in 1 s on this road the body's vertical
# acceleration spans 1.5-3.8 m/s^2 (DCC, HPS, M-PID), every stroke more than 10 mm and every active valve
# current more than 2 mA; before convex10's obstacle they span 1e-6 m/s^2, 1e-9 m and 1e-9 A.
MIN_BODY_ACCEL_PTP_M_S2 = 0.5
MIN_STROKE_PTP_M = 1e-3
MIN_CURRENT_PTP_A = 1e-4

# The corner's own telemetry: on its telemetry topic (which a bag records), not on the valve link, so the
# plant's run record holds NaN for them in a graph run with controllers (plant_sim.command_from_valve).
TELEMETRY_ONLY = ("force_error_n", "stroke_reference_m", "sliding_variable", "disturbance_estimate")
# CornerTelemetry's field of each
TELEMETRY_FIELDS = {"force_error_n": "force_error", "stroke_reference_m": "stroke_reference",
                    "sliding_variable": "sliding_variable", "disturbance_estimate": "disturbance_estimate"}


def rough_road(duration_s: float, *, seed: int = 30, name: str = "rough_c30") -> Scenario:
    """ISO 8608 class C at 30 km/h, rough under every wheel from the first step (no fade-in)."""
    road = IsoRandomRoad(iso_class="C", seed=seed, start_m=ROUGH_START_M, fade_in_m=0.0)
    return Scenario(name=name, description="ISO 8608 class C under every wheel from step 0, 30 km/h (tests)",
                    speed_m_s=ROUGH_SPEED_M_S, duration_s=float(duration_s),
                    road=RoadSpec(components=(road,), resolution_m=0.01))


def assert_moves(record, controller: str, steps: slice = slice(None), corners=None) -> None:
    """The body, every stroke and (active controllers) every valve current of ``corners`` (all by default)
    vary over ``steps`` well beyond leakage creep."""
    s = record.signals
    picked = range(len(record.corners)) if corners is None else [record.corners.index(c) for c in corners]
    accel = np.ptp(s["body_accel_m_s2"][steps])
    assert accel > MIN_BODY_ACCEL_PTP_M_S2, f"body acceleration spans only {accel:g} m/s^2: the truck did not move"
    for i in picked:
        stroke = np.ptp(s["stroke_m"][steps, i])
        assert stroke > MIN_STROKE_PTP_M, f"{record.corners[i]}: stroke spans only {stroke:g} m"
        if controller != "hps":
            current = np.ptp(s["current_a"][steps, i])
            assert current > MIN_CURRENT_PTP_A, f"{record.corners[i]}: valve current spans only {current:g} A"


def first_difference(a: np.ndarray, b: np.ndarray) -> tuple[int, int | None] | None:
    """(step, column) of the first element whose bits differ (None: all equal); column None for (steps,)."""
    size = a.dtype.itemsize
    ba = np.ascontiguousarray(a).view(np.uint8).reshape(*a.shape, size)
    bb = np.ascontiguousarray(b).view(np.uint8).reshape(*b.shape, size)
    differs = np.argwhere(np.any(ba != bb, axis=-1))
    if differs.size == 0:
        return None
    first = differs[0]
    return int(first[0]), (int(first[1]) if a.ndim == 2 else None)


def assert_same_record(graph, engine, *, steps: slice = slice(None), keys=None, columns=None,
                       controller: str | None = None) -> None:
    """Every signal of the two records (or ``keys``) over ``steps`` (and, for per-corner signals, the corner
    ``columns``), bit for bit: same signals, dtypes, shapes and bytes (so NaN == NaN and 0.0 != -0.0).
    A failure names the signal, the first differing step and corner, and both values.

    With an active ``controller`` ("dcc", "mpid") the graph's TELEMETRY_ONLY signals must be NaN (the plant
    never sees them; :func:`assert_same_telemetry` compares them from a bag) and the rest are compared."""
    ga, ea = graph.signals, engine.signals
    if keys is None:
        assert sorted(ga) == sorted(ea), f"the records hold different signals: {sorted(set(ga) ^ set(ea))}"
        keys = sorted(ga)
    assert graph.corners == engine.corners
    if controller not in (None, "hps"):
        for key in set(keys) & set(TELEMETRY_ONLY):
            assert np.all(np.isnan(np.asarray(ga[key])[steps])), f"{key}: the plant learnt it from the valve link?"
        keys = [k for k in keys if k not in TELEMETRY_ONLY]
    differing = []
    for key in keys:
        a, b = np.asarray(ga[key])[steps], np.asarray(ea[key])[steps]
        if columns is not None and a.ndim == 2:
            a, b = a[:, columns], b[:, columns]
        assert a.dtype == b.dtype and a.shape == b.shape, (key, a.dtype, a.shape, b.dtype, b.shape)
        where = first_difference(a, b)
        if where is not None:
            step, col = where
            differing.append(((steps.start or 0) + step, key, col, a[step] if col is None else a[step, col],
                              b[step] if col is None else b[step, col]))
    if differing:  # the earliest first: a later signal's difference is usually its consequence
        differing.sort(key=lambda d: d[0])
        step, key, col, got, want = differing[0]
        corner = "" if col is None else f", column {col}"
        raise AssertionError(f"{key} first differs at step {step}{corner}: graph {got!r}, engine {want!r}; "
                             f"differing: {', '.join(f'{d[1]}@{d[0]}' for d in differing)}")

def telemetry_from_bag(bag, corners, steps: int, namespace: str = "/") -> dict[str, np.ndarray]:
    """The TELEMETRY_ONLY signals as (steps, corners) arrays from the corners' telemetry topics in ``bag``,
    indexed by each message's own step (NaN where a step has no message)."""
    from rclpy.serialization import deserialize_message  # noqa: PLC0415
    from vehicle_dcc_msgs.msg import CornerTelemetry  # noqa: PLC0415

    from vehicle_dcc import topics  # noqa: PLC0415
    from vehicle_dcc.recording import read_bag  # noqa: PLC0415

    out = {key: np.full((steps, len(corners)), np.nan) for key in TELEMETRY_ONLY}
    column = {topics.resolve(topics.corner_telemetry(c), namespace): i for i, c in enumerate(corners)}
    for msg in read_bag(bag, topics=list(column)):
        t = deserialize_message(msg.data, CornerTelemetry)
        if t.step < steps:
            for key, name in TELEMETRY_FIELDS.items():
                out[key][t.step, column[msg.topic]] = getattr(t, name)
    return out


def assert_same_telemetry(bag, engine, namespace: str = "/") -> None:
    """The corners' telemetry in ``bag``, every TELEMETRY_ONLY signal of every step, bit for bit against
    ``engine``'s record."""
    got = telemetry_from_bag(bag, engine.corners, engine.steps, namespace)
    for key in TELEMETRY_ONLY:
        where = first_difference(got[key], np.asarray(engine.signals[key]))
        assert where is None, (f"telemetry {key} first differs at step {where[0]}, corner {engine.corners[where[1]]}: "
                               f"bag {got[key][where]!r}, engine {engine.signals[key][where]!r}")
