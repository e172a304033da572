"""Cost per step of the ``/plant/state`` message the plant publishes every step when recording.

Three ways to produce the serialized bytes of one step (a DCC run of convex10, 3 axles):

- ``packed``: ``vehicle_dcc.recording.plant_state.pack`` (struct, what plant_sim publishes);
- ``object``: a vehicle_dcc_msgs/PlantState object with six CornerState children, filled field by field
  (``nodes.recording.plant_state_message``), then rclpy's ``serialize_message`` (what ``publish`` of an
  object does before the bytes reach DDS);
- ``legacy``: the previous version's std_msgs/Float64MultiArray (20 labelled layout dimensions, 104
  values), built and serialized the same way.

Each figure is the median over ``REPEATS`` passes of the per-step mean over ``STEPS`` recorded steps.
Run alone: ``python bench/bench_plant_state.py``; ``run()`` returns the figures as a dict.
"""
from __future__ import annotations

import statistics
import time

from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vehicle_dcc.recording import plant_state
from vehicle_dcc.control.registry import make_corner_law
from vehicle_dcc.sim.engine import COMMAND_FIELDS
from vehicle_dcc.ros.nodes.recording import plant_state_message
from vehicle_dcc.params import load_config
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import load_scenario

STEPS = 500
REPEATS = 5


def _legacy(step, row, commands):
    """The previous version's message (its pack_record_row, restated here as the baseline)."""
    dims, data = [MultiArrayDimension(label="step", size=1, stride=0)], [float(step)]
    for key, value in row.items():
        values = value.tolist() if hasattr(value, "tolist") and getattr(value, "ndim", 0) else [value]
        dims.append(MultiArrayDimension(label=key, size=len(values), stride=len(values) if len(values) > 1 else 0))
        data.extend(float(v) for v in values)
    for key, attr, _ in COMMAND_FIELDS:
        dims.append(MultiArrayDimension(label="command." + key, size=len(commands), stride=len(commands)))
        data.extend(float(getattr(c, attr)) for c in commands)
    msg = Float64MultiArray()
    msg.layout.dim = dims
    msg.data = data
    return msg


def _steps():
    config = load_config()
    plant = Plant(config, load_scenario("convex10"), suspension="active")
    corners = config.vehicle.geometry.ids
    laws = [make_corner_law("dcc", c, config) for c in corners]
    out = []
    for _ in range(STEPS):
        commands = [law.update(m) for law, m in zip(laws, plant.corner_measurements())]
        out.append((plant.step, plant.log_row(), commands))
        plant.advance([c.current_a for c in commands])
    return corners, out


def run() -> dict[str, float]:
    corners, steps = _steps()
    ways = {
        "packed": lambda k, row, cmds: plant_state.pack(k, (0, k), row, cmds, corners),
        "object": lambda k, row, cmds: serialize_message(plant_state_message(k, row, cmds, corners, (0, k))),
        "legacy": lambda k, row, cmds: serialize_message(_legacy(k, row, cmds)),
    }
    figures = {}
    for name, make in ways.items():
        passes = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            for k, row, cmds in steps:
                make(k, row, cmds)
            passes.append((time.perf_counter() - start) / len(steps))
        figures[f"{name}_us_per_step"] = statistics.median(passes) * 1e6
    figures["packed_bytes"] = len(ways["packed"](*steps[0]))
    figures["legacy_bytes"] = len(ways["legacy"](*steps[0]))
    return figures


if __name__ == "__main__":
    for key, value in run().items():
        print(f"{key:24s} {value:10.1f}")
