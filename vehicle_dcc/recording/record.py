"""The run record rebuilt from a bag: what ``report`` and ``replay`` read from a recorded run.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from .. import topics as topic_names
from ..errors import BagError
from . import plant_state
from .files import load_run_config
from .reader import BagReader, bag_topic

PLANT_STATE_TOPIC = topic_names.PLANT_STATE
PLANT_STATE_TYPE = plant_state.TYPE  # vehicle_dcc_msgs/msg/PlantState; the field names: vehicle_dcc.recording.plant_state


def record_from_bag(path: Path | str):
    """Rebuild the run's :class:`~vehicle_dcc.sim.engine.RunRecord` and its config from a bag alone.

    Needs the bag's ``vehicle_dcc`` metadata (parameters) and the ``/plant/state`` topic
    (``vehicle_dcc_msgs/PlantState``, or the previous versions' ``std_msgs/Float64MultiArray``). Steps
    are taken in step order, each once (the first message of a step; a duplicate must be identical).
    """
    import numpy as np  # noqa: PLC0415

    from ..sim.engine import COMMAND_FIELDS, RunRecord  # noqa: PLC0415

    reader = BagReader(path)
    state_topic = bag_topic(reader, PLANT_STATE_TOPIC)
    if state_topic not in reader.topics:
        raise BagError(f"bag {reader.path} has no {state_topic} topic (the plant's per-step record); "
                       f"it holds {', '.join(sorted(reader.topics))}. Record the run with the imu_logger of "
                       "this version to report from the bag")
    config = load_run_config(reader.run_metadata)
    corners = config.vehicle.geometry.ids
    # This version's PlantState, or a previous version's Float64MultiArray (still read: old bags load).
    read_row = plant_state.reader_for(reader.topics[state_topic].type_name,
                                      (reader.run_metadata or {}).get("project_version"))
    rows: dict[int, tuple[dict[str, Any], dict[str, list[float]] | None]] = {}
    first_raw: dict[int, bytes] = {}
    bag = BagReader(path, topics=[state_topic])
    for msg, decoded in bag.decoded():
        step, row, commands = read_row(decoded)
        if step in first_raw:
            if first_raw[step] != msg.data:
                raise BagError(f"{state_topic}: step {step} recorded twice with different values")
            continue
        first_raw[step] = msg.data
        rows[step] = (row, commands)
    if not rows:
        raise BagError(f"bag {reader.path}: {state_topic} holds no messages")
    steps = sorted(rows)
    missing = sorted(set(range(steps[0], steps[-1] + 1)) - set(steps))
    if steps[0] != 0 or missing:
        raise BagError(f"bag {reader.path}: {state_topic} lacks steps "
                       f"{([*range(0, steps[0])] + missing)[:10]} (of {steps[-1] + 1}); the record cannot be rebuilt")
    signals: dict[str, np.ndarray] = {}
    for key in rows[steps[0]][0]:
        signals[key] = np.array([rows[k][0][key] for k in steps], dtype=np.float64)
    n = len(corners)
    for key, _, dtype in COMMAND_FIELDS:
        values = [rows[k][1][key] if rows[k][1] is not None else [0] * n for k in steps]
        signals[key] = np.array(values, dtype=np.float64).astype(dtype)
    return RunRecord(tuple(corners), config.simulation.control_period_s, signals), config, reader.run_metadata
