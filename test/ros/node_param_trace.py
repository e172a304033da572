"""What the core objects of each node read from the configuration, traced attribute by attribute.

A node declares the parameters of ``vehicle_dcc.sim.batch.NODE_PARAMETERS``, which traces the registered
laws and the plant itself, varying every choice it sees read. This module is the independent check: it
builds by hand what each node builds from its configuration (the plant for every controller, a corner in
every mode, inner loop and force loop, the M-PID law), in the variants a reader of the code lists, runs a
few steps of each, and records every ``section.field`` read on the way (params.TracedConfig, properties
such as ``vehicle.geometry`` resolved to the fields they read).
"""
from __future__ import annotations

import numpy as np

from vehicle_dcc.params import INNER_LOOPS, TracedConfig, load_config


def _corner_reads(config, mode):
    from vehicle_dcc.control import CornerController
    from vehicle_dcc.signals import CornerMeasurement, StrokeReferenceSample

    reads: set[str] = set()
    law = CornerController("l1", TracedConfig(config, reads), mode)
    for step in range(5):
        m = CornerMeasurement(step=step, cap_pressure_pa=6.0e6 + 1e4 * step, rod_pressure_pa=2.0e6,
                              stroke_m=0.001 * step, stroke_rate_m_s=0.01)
        law.update(m, StrokeReferenceSample(step, 0.001, 0.0, 0.0) if mode == "servo" else None)
    return reads


def traced_reads() -> dict[str, set[str]]:
    """Node name -> every dotted parameter its core objects read, in every mode the node can run."""
    from vehicle_dcc.control import MpidController
    from vehicle_dcc.model.plant import Plant
    from vehicle_dcc.model.scenarios import load_scenario

    base = load_config()
    scenario = load_scenario("convex10")
    plant: set[str] = set()
    # plant_sim runs hps as passive, dcc and mpid as active; the passive strut may be hydro-pneumatic
    hydropneumatic = base.replace(passive={"model": "hydropneumatic"})
    for config, suspension in ((base, "passive"), (hydropneumatic, "passive"), (base, "active")):
        p = Plant(TracedConfig(config, plant), scenario, suspension=suspension)
        for _ in range(3):
            p.imu_sample()
            p.log_row()
            p.corner_measurements()
            p.sensor_lists()
            p.log_vector()
            p.advance(np.zeros(len(base.vehicle.geometry.ids)))
    corner: set[str] = set()
    stroke_servo = base.replace(force_loop={"dcc_corner_loop": "stroke_servo", "servo_corner_loop": "stroke_servo"})
    for loop in INNER_LOOPS:
        config = stroke_servo.replace(servo={"inner_loop": loop})
        for mode in ("dcc", "servo"):
            corner |= _corner_reads(config, mode)
    for damping in (0.0,):  # servo mode without the base impedance (the rigid position servo)
        corner |= _corner_reads(stroke_servo.replace(servo={"compliance_damping_n_s_m": damping}), "servo")
    # the velocity-compensated corners (control/force_loop.py), DCC and M-PID
    vc = base.replace(force_loop={"dcc_corner_loop": "velocity_compensated",
                                  "servo_corner_loop": "velocity_compensated"})
    for mode in ("dcc", "servo"):
        corner |= _corner_reads(vc, mode)
    mpid: set[str] = set()
    law = MpidController(TracedConfig(base, mpid))
    p = Plant(base, scenario, suspension="active")
    for _ in range(3):
        law.update(p.imu_sample())
        p.advance(np.zeros(len(base.vehicle.geometry.ids)))
    mpid.add("vehicle.gravity_m_s2")  # the node itself: the IMU's specific force back to acceleration
    # the plant and corner nodes themselves: which step's reference a servo answer applied (the CAN timing)
    plant.add("mpid.reference_latency_steps")
    corner.add("mpid.reference_latency_steps")
    return {"plant_sim": plant, "corner_controller": corner, "mpid_controller": mpid}
