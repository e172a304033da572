"""Start-up of the nodes that run compiled laws: the time from a corner_controller (dcc mode) or
mpid_controller process's start to the first message it publishes, with numba's disk cache warm, and
once with an empty cache (every kernel compiled in the process; ``NUMBA_CACHE_DIR`` pointed at a fresh
directory, which fills it).

This process plays the plant: once the node's readers have matched it sends step 0's samples (a corner's
pressure and stroke, or the IMU) every 20 ms, and the figure is taken when the first answer (a valve
command, or a stroke reference) arrives. It includes the interpreter's start, every import, the kernels'
load (or compilation), the node's construction and DDS discovery. Issue 23 item 4's budget: < 2 s warm.

Run alone: ``.venv/bin/python bench/bench_startup.py [--repeat N] [--no-cold]``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vehicle_dcc.ros.env import DomainClaim, isolated_environment

BUDGET_S = 2.0


def start_to_first_message(node: str, cache_dir: str | None) -> float:
    """Seconds from the node process's start to its first published message."""
    import rclpy
    from sensor_msgs.msg import Imu
    from vehicle_dcc_msgs.msg import ChamberPressures, StrokeReference, StrokeState, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.params import load_config
    from vehicle_dcc.ros.launch import write_params_file
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS, CONTROL_READER_QOS, make_executor, period_ns, step_stamp
    from vehicle_dcc.ros.nodes.wire import pack_imu, pack_pressures, pack_stroke
    from vehicle_dcc.signals import quaternion_from_pitch_roll

    config = load_config()
    with tempfile.TemporaryDirectory() as tmp, DomainClaim() as claim:
        env = isolated_environment(claim.domain_id)
        if cache_dir is not None:
            env["NUMBA_CACHE_DIR"] = cache_dir
        params = write_params_file(config, Path(tmp) / "params.yaml")
        module = "corner_controller" if node == "corner" else "mpid_controller"
        argv = [sys.executable, "-m", f"vehicle_dcc.ros.nodes.{module}", "--ros-args", "--params-file", str(params)]
        if node == "corner":
            argv += ["-r", "__node:=corner_controller_l1", "-p", "corner:=l1", "-p", "mode:=dcc"]
        os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION",
                                                "FASTRTPS_DEFAULT_PROFILES_FILE") if k in env})
        log_path = Path(tmp) / "node.log"
        rclpy.init()
        plant = rclpy.create_node(topics.PLANT_NODE)
        answered: list[float] = []
        try:
            corners = config.vehicle.geometry.ids
            if node == "corner":
                writers = [plant.create_publisher(ChamberPressures, topics.corner_pressure("l1"), CONTROL_QOS),
                           plant.create_publisher(StrokeState, topics.corner_stroke("l1"), CONTROL_QOS)]
                plant.create_subscription(ValveCommand, topics.corner_valve_current("l1"),
                                          lambda _: answered.append(time.perf_counter()), CONTROL_READER_QOS, raw=True)
            else:
                writers = [plant.create_publisher(Imu, topics.IMU, CONTROL_QOS)]
                for c in corners:
                    plant.create_subscription(StrokeReference, topics.corner_stroke_reference(c),
                                              lambda _: answered.append(time.perf_counter()), CONTROL_READER_QOS,
                                              raw=True)
            executor = make_executor()
            executor.add_node(plant)
            stamp = step_stamp(0, period_ns(config))
            a = config.actuator
            p2 = config.actuator.supply_pressure_pa / 2.0
            p1 = (config.dcc.force_target_n + p2 * a.rod_area_m2) / a.cap_area_m2
            samples = ([pack_pressures(0, stamp, "l1", p1, p2), pack_stroke(0, stamp, "l1", 0.0, 0.0)] if node == "corner"
                       else [pack_imu(stamp, "base_link", quaternion_from_pitch_roll(0.0, 0.0), (0.0, 0.0, 0.0),
                                      (0.0, 0.0, config.vehicle.gravity_m_s2))])
            with open(log_path, "wb") as log:
                started = time.perf_counter()
                proc = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
                try:
                    deadline = started + 120.0
                    sent = 0.0
                    while not answered:
                        now = time.perf_counter()
                        if now - sent > 0.02 and all(w.get_subscription_count() >= 1 for w in writers):
                            for w, data in zip(writers, samples):
                                w.publish(data)
                            sent = now
                        executor.spin_once(timeout_sec=0.005)
                        if proc.poll() is not None or now > deadline:
                            raise RuntimeError(f"the {node} node did not answer:\n" + log_path.read_text())
                    return answered[0] - started
                finally:
                    proc.terminate()
                    try:
                        proc.wait(timeout=10)
                    except subprocess.TimeoutExpired:
                        proc.kill()
                        proc.wait()
        finally:
            plant.destroy_node()
            rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="warm-cache starts per node (default 3)")
    parser.add_argument("--no-cold", action="store_true", help="skip the empty-cache start")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: must be >= 1")
    load = "/".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"node start-up, process start to first published message (load {load})")
    for node in ("corner", "mpid"):
        start_to_first_message(node, None)   # fills the default cache if it is not yet
        warm = [start_to_first_message(node, None) for _ in range(args.repeat)]
        line = (f"  {node:<7} warm cache: {', '.join(f'{t:.2f}' for t in warm)} s (worst {max(warm):.2f} s; budget "
                f"{BUDGET_S:.0f} s: {'met' if max(warm) < BUDGET_S else 'not met'})")
        if not args.no_cold:
            with tempfile.TemporaryDirectory() as cache:
                cold = start_to_first_message(node, cache)
            line += f"; empty cache (every kernel compiled): {cold:.2f} s"
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
