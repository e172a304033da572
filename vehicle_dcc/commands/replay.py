"""Replay a recorded bag onto the ROS graph, or re-run one corner's controller against it.

Replay publishes every selected message's stored bytes unchanged (same topics, same types, QoS
reliability/durability as the recording's publishers offered) at the recorded log-time spacing,
scaled by --rate. --clock also publishes /clock (rosgraph_msgs/Clock) carrying each message's
log time, as `ros2 bag play --clock` does; a recorded /clock topic is then not replayed.
The ROS domain is the environment's ROS_DOMAIN_ID (validated, never changed).

--verify-controller CORNER publishes nothing: it feeds that corner's recorded pressure and stroke
messages (and stroke references in servo mode) in step order into a fresh in-process
corner law (from the law registry, the corner law of the bag's architecture) built from the parameters
stored in the bag, exactly as the corner_controller node converts them, and compares each valve current with the recorded
/corner/<c>/valve_current bit for bit. Exit 0 when every answered step matches, 1 otherwise.
"""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from ..errors import BagError

NAME = "replay"
HELP = "republish a bag with its original timing, or verify a corner controller against it"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", type=Path, help="bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1.0)")
    parser.add_argument("--loop", action="store_true", help="play again from the start when done (Ctrl-C stops)")
    parser.add_argument("--topics", nargs="+", metavar="T", help="replay only these topics (each must be in the bag)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag (log time)")
    parser.add_argument("--clock", action="store_true", help="publish /clock from the messages' log times")
    parser.add_argument("--delay", type=float, default=0.5, metavar="S",
                        help="wait S seconds after creating publishers so subscribers can match (default 0.5)")
    parser.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                        help="before playing, wait (up to 30 s) until every replayed topic has N subscribers, "
                             "then --delay more seconds for their readers to match too")
    parser.add_argument("--verify-controller", metavar="CORNER",
                        help="re-run this corner's controller on its recorded inputs and compare valve currents")


# --------------------------------------------------------------------------- replay

def _check_args(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise BagError(f"--rate {args.rate}: must be a finite number > 0")
    if not (math.isfinite(args.start_offset) and args.start_offset >= 0):
        raise BagError(f"--start-offset {args.start_offset}: must be >= 0 seconds")
    if not (math.isfinite(args.delay) and args.delay >= 0):
        raise BagError(f"--delay {args.delay}: must be >= 0 seconds")
    domain = os.environ.get("ROS_DOMAIN_ID")
    if domain:
        from ..ros.env import validate_domain_id  # noqa: PLC0415

        validate_domain_id(domain)


def __getattr__(name: str):
    # The ROS half (rclpy, the messages) is vehicle_dcc.ros.replay, loaded when asked for: verify_controller and
    # VerifyResult stay importable from here, as they were before they moved.
    if name in ("verify_controller", "VerifyResult", "replay"):
        from ..ros import replay as ros_replay  # noqa: PLC0415

        return getattr(ros_replay, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run(args: argparse.Namespace) -> int:
    from ..ros.replay import replay, verify_controller  # noqa: PLC0415 - rclpy and the messages load here

    _check_args(args)
    if args.verify_controller:
        result = verify_controller(args.path, args.verify_controller)
        print(f"corner {result.corner} ({result.mode} law), fresh in-process law vs recorded "
              f"valve currents: {result.compared} steps compared, {result.matches} bit-identical, "
              f"{len(result.mismatches)} mismatched, {len(result.unanswered_steps)} steps without a recorded "
              f"answer, {result.inconsistent_duplicates} inconsistent duplicate answers")
        for topic, steps in result.missing_inputs.items():
            print(f"  the bag lacks input {topic} at {len(steps)} step(s) {steps[:10]}: the controller was "
                  f"replayed only up to step {result.replayed_through}")
        for m in result.mismatches[:10]:
            print(f"  mismatch at step {m['step']}: recomputed {m['recomputed_a']!r} A, recorded {m['recorded_a']!r} A,"
                  f" flags (saturated, fallback, faults) {m['recomputed_flags']} vs {m['recorded_flags']}")
        return 0 if result.ok else 1
    return replay(args)
