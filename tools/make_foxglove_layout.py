"""Write the Foxglove Studio layout for this project's bags (config/foxglove/vehicle_dcc.json).

The layout is generated, not hand-edited, so its topic names come from vehicle_dcc/topics.py and its
corner labels from vehicle_dcc/corners.py; test_foxglove_layout.py checks that the shipped file is
this script's output and that every path it plots exists in a recorded bag's schema.

Panels (Foxglove's layout JSON: ``configById`` per panel, ``layout`` the split tree): body heave
acceleration (/plant/state and the /imu/data sensor view), pitch and roll, and per corner stroke,
actuator force and valve current, from /plant/state; a Raw Messages panel on /plant/state.
Per-corner values are addressed by index (``corners[0]`` ...), which Foxglove supports in every
version, with the corner id as the series label; index i is corner i of the canonical order.

Topic names are the project's relative names resolved in a namespace (the root by default; a bag
of ``--namespace /truck2`` needs ``--namespace /truck2``), because Foxglove matches them exactly.

    python tools/make_foxglove_layout.py [--axles 3] [--namespace /] [--output config/foxglove/vehicle_dcc.json]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vehicle_dcc import topics
from vehicle_dcc.corners import corner_ids

DEFAULT_OUTPUT = Path(__file__).resolve().parents[1] / "config" / "foxglove" / "vehicle_dcc.json"


def _series(path: str, label: str) -> dict:
    # receiveTime: the bag's log time, the x axis Foxglove plays back on (header stamps are sim time
    # from 0, which would sit decades before the bag's start on a timestamp axis).
    return {"value": path, "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _plot(title: str, series: list[dict]) -> dict:
    return {"title": title, "paths": series, "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True,
            "legendDisplay": "floating", "showPlotValuesInLegend": False, "isSynced": True, "xAxisVal": "timestamp",
            "sidebarDimension": 240}


def layout(axles: int = 3, namespace: str = topics.ROOT_NAMESPACE) -> dict:
    corners = corner_ids(axles)
    namespace = topics.validate_namespace(namespace)
    state = topics.resolve(topics.PLANT_STATE, namespace)
    imu = topics.resolve(topics.IMU, namespace)

    def per_corner(field: str) -> list[dict]:
        return [_series(f"{state}.corners[{i}].{field}", c) for i, c in enumerate(corners)]

    panels = {
        "Plot!body_acceleration": _plot("Body heave acceleration [m/s²]", [
            _series(f"{state}.body.heave_acceleration", "plant: heave acceleration"),
            _series(f"{imu}.linear_acceleration.z", "imu: linear_acceleration.z")]),
        "Plot!pitch_roll": _plot("Pitch (nose up +) and roll (left up +) [rad]", [
            _series(f"{state}.body.pitch", "pitch"), _series(f"{state}.body.roll", "roll")]),
        "Plot!stroke": _plot("Actuator stroke [m]", per_corner("stroke")),
        "Plot!actuator_force": _plot("Actuator force [N]", per_corner("actuator_force")),
        "Plot!valve_current": _plot("Valve current [A]", per_corner("valve_current")),
        "RawMessages!plant_state": {"topicPath": state, "diffEnabled": False, "diffMethod": "custom",
                                    "diffTopicPath": "", "showFullMessageForDiff": False},
    }
    tree = {
        "direction": "column", "splitPercentage": 50,
        "first": {"direction": "row", "splitPercentage": 34, "first": "Plot!body_acceleration",
                  "second": {"direction": "row", "splitPercentage": 50, "first": "Plot!pitch_roll",
                             "second": "RawMessages!plant_state"}},
        "second": {"direction": "row", "splitPercentage": 34, "first": "Plot!stroke",
                   "second": {"direction": "row", "splitPercentage": 50, "first": "Plot!actuator_force",
                              "second": "Plot!valve_current"}},
    }
    return {"configById": panels, "globalVariables": {}, "userNodes": {}, "linkedGlobalVariables": [],
            "playbackConfig": {"speed": 1.0}, "layout": tree}


def render(axles: int = 3, namespace: str = topics.ROOT_NAMESPACE) -> str:
    return json.dumps(layout(axles, namespace), indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--axles", type=int, default=3, help="axle count of the truck the bags are of (default 3)")
    parser.add_argument("--namespace", default=topics.ROOT_NAMESPACE,
                        help="ROS namespace the bags' run used (default /, the root)")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help="layout file to write ('-': stdout)")
    args = parser.parse_args(argv)
    from vehicle_dcc.errors import ConfigError  # noqa: PLC0415

    try:
        text = render(args.axles, args.namespace)
    except ConfigError as err:
        parser.error(str(err))
    if str(args.output) == "-":
        sys.stdout.write(text)
    else:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
