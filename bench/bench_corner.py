"""CPU per control step of one corner_controller process (dcc or servo mode), fed by a stub plant.

The corner runs as its own process exactly as in a run (``python -m vehicle_dcc.ros.nodes.corner_controller``
over real DDS); this process plays the plant (and, in servo mode, the central node): in lockstep it
publishes step k's pressure and stroke samples (and the signed stroke reference tagged k) and waits
for the corner's valve answer to step k before it sends step k + 1. The inputs are corner l1's of an
in-process convex10 run, and every answer is checked against that run's current bit for bit.

What it prints: the corner's CPU per step over the steady part (every thread, from
``/proc/<pid>/task/*/schedstat``, in ns), split by thread (the main thread runs the executor and the
law; Fast DDS's receive threads are ``dds.*``), the steps per second of the ping-pong, and the load
average. Without the plant's own work and the other five corners, the figure moves much less with
the machine's load than ``bench_graph.py``'s CPU per step does, so A/B comparisons need fewer runs;
the absolute figure is lower than in a full graph (fewer cache misses, no competition for the core).

Run alone: ``.venv/bin/python bench/bench_corner.py [--mode dcc|servo] [--steps N] [--repeat R]
[--telemetry]``.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from vehicle_dcc.ros.env import DomainClaim, isolated_environment


def _load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def inputs(mode: str, steps: int):
    """Corner l1's sensor samples, the central node's reference for l1 tagged with each step (servo),
    and l1's current, from an in-process convex10 run of ``steps`` steps."""
    from vehicle_dcc.control import ReferenceLatency
    from vehicle_dcc.sim.engine import build_controllers
    from vehicle_dcc.params import load_config
    from vehicle_dcc.model.plant import Plant
    from vehicle_dcc.model.scenarios import load_scenario

    config = load_config()
    period = config.simulation.control_period_s
    scenario = replace(load_scenario("convex10"), duration_s=steps * period)
    controller = "mpid" if mode == "servo" else "dcc"
    plant = Plant(config, scenario, suspension="active")
    central, corners = build_controllers(config, controller)
    latency = ReferenceLatency(config.mpid.reference_latency_steps, len(corners)) if central else None
    samples, references, currents = [], [], []
    while not plant.finished and len(samples) < steps:
        step = plant.step
        cap, rod, stroke, rate = plant.sensor_lists()
        applied = [None] * len(corners)
        if central is not None:
            tagged = central.update(plant.imu_sample())
            references.append(replace(tagged[0], step=step))
            applied = latency.push(step, tagged)
        out = [c.update_values(step, cap[i], rod[i], stroke[i], rate[i], applied[i]) for i, c in enumerate(corners)]
        samples.append((step, cap[0], rod[0], stroke[0], rate[0]))
        currents.append(out[0])
        plant.advance(out)
    return config, samples, references, currents


def cpu_by_thread(pid: int) -> dict[str, int]:
    """ns on CPU so far of every thread of ``pid``, summed by thread name, and (as "wake-ups") the
    main thread's voluntary context switches: how often it went to sleep waiting for something."""
    out: dict[str, int] = defaultdict(int)
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as f:
                name = f.read().strip()
            with open(f"/proc/{pid}/task/{tid}/schedstat") as f:
                ns = int(f.read().split()[0])
            if tid == str(pid):
                with open(f"/proc/{pid}/task/{tid}/status") as f:
                    out["wake-ups"] = next(int(line.split()[1]) for line in f
                                           if line.startswith("voluntary_ctxt_switches"))
        except OSError:
            continue
        # dds.shm.7411 and dds.udp.7412: one kind, whatever port
        out[".".join(name.split(".")[:2]) if name.startswith("dds.") else name] += ns
    return out


def run_once(mode: str, samples, references, currents, config, *, telemetry: bool, warmup: int) -> dict:
    import rclpy
    from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeReference, StrokeState, ValveCommand

    from vehicle_dcc import topics
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS, CONTROL_READER_QOS, make_executor, period_ns, step_stamp
    from vehicle_dcc.ros.nodes.convert import reference_message, stamp
    from vehicle_dcc.ros.nodes.wire import pack_pressures, pack_stroke, read_valve
    from vehicle_dcc.ros.launch import write_params_file
    from vehicle_dcc.bus.secoc import KEY_ENV, new_run_key, reference_mac

    steps = len(samples)
    key = new_run_key()
    with tempfile.TemporaryDirectory() as tmp, DomainClaim() as claim:
        env = isolated_environment(claim.domain_id)
        if mode == "servo":
            env[KEY_ENV] = key.hex()
        params = write_params_file(config, Path(tmp) / "params.yaml")
        argv = [sys.executable, "-m", "vehicle_dcc.ros.nodes.corner_controller", "--ros-args",
                "-r", "__node:=corner_controller_l1", "--params-file", str(params), "-p", "corner:=l1",
                "-p", f"mode:={mode}", "-p", f"run_steps:={steps}", "-p", f"recorders:={1 if telemetry else 0}"]
        log = open(Path(tmp) / "corner.log", "wb")  # noqa: SIM115
        corner = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                                "RMW_IMPLEMENTATION") if k in env})
        if "FASTRTPS_DEFAULT_PROFILES_FILE" in env:
            os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"]
        rclpy.init()
        node = rclpy.create_node(topics.PLANT_NODE)
        try:
            pressure_pub = node.create_publisher(ChamberPressures, topics.corner_pressure("l1"), CONTROL_QOS)
            stroke_pub = node.create_publisher(StrokeState, topics.corner_stroke("l1"), CONTROL_QOS)
            answers: dict[int, float] = {}
            node.create_subscription(ValveCommand, topics.corner_valve_current("l1"),
                                     lambda data: answers.__setitem__(*_answer(read_valve(data))),
                                     CONTROL_READER_QOS, raw=True)
            if telemetry:
                node.create_subscription(CornerTelemetry, topics.corner_telemetry("l1"), lambda _: None,
                                         CONTROL_QOS, raw=True)
            reference_pub = None
            if mode == "servo":
                central = rclpy.create_node(topics.MPID_NODE)
                reference_pub = central.create_publisher(StrokeReference, topics.corner_stroke_reference("l1"),
                                                         CONTROL_QOS)
            executor = make_executor()
            executor.add_node(node)
            deadline = time.monotonic() + 60.0
            while pressure_pub.get_subscription_count() < 1 or stroke_pub.get_subscription_count() < 1 or (
                    reference_pub is not None and reference_pub.get_subscription_count() < 1):
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline or corner.poll() is not None:
                    raise RuntimeError("the corner did not come up:\n" + (Path(tmp) / "corner.log").read_text())
            period = period_ns(config)
            freshness = 0
            t_start = cpu_start = None
            for k, (step, cap, rod, x, rate) in enumerate(samples):
                t = step_stamp(step, period)
                sensor_bytes = (pack_pressures(step, t, "l1", cap, rod), pack_stroke(step, t, "l1", x, rate))
                ref_msg = None
                if reference_pub is not None:
                    freshness += 1
                    r = references[k]
                    ref_msg = reference_message(r, "l1", stamp(t), freshness)
                    ref_msg.mac = list(reference_mac(key, "l1", r, freshness))
                if k == warmup:
                    t_start, cpu_start = time.perf_counter(), cpu_by_thread(corner.pid)
                sent = 0.0
                while step not in answers:
                    now = time.monotonic()
                    if now - sent > 0.2:  # first send, and the plant's re-send while it waits
                        pressure_pub.publish(sensor_bytes[0])
                        stroke_pub.publish(sensor_bytes[1])
                        if ref_msg is not None:
                            reference_pub.publish(ref_msg)
                        sent = now
                    executor.spin_once(timeout_sec=0.05)
                    if corner.poll() is not None:
                        raise RuntimeError("the corner exited:\n" + (Path(tmp) / "corner.log").read_text())
            wall = time.perf_counter() - t_start
            cpu_end = cpu_by_thread(corner.pid)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
            if corner.poll() is None:
                corner.send_signal(signal.SIGTERM)
            code = corner.wait(timeout=30)
            log.close()
        wrong = [s for s, (step, *_), c in zip(range(steps), samples, currents) if answers[step] != c]
        if wrong:
            raise RuntimeError(f"answers differ from the in-process law at steps {wrong[:10]}")
        measured = steps - warmup
        wakeups = (cpu_end.pop("wake-ups") - cpu_start.pop("wake-ups")) / measured
        return {"cpu_us": {n: (cpu_end.get(n, 0) - cpu_start.get(n, 0)) / measured / 1e3 for n in cpu_end},
                "wakeups": wakeups, "steps_per_s": measured / wall, "exit": code}


def _answer(valve) -> tuple[int, float]:
    return valve.step, valve.current


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mode", default="dcc", choices=("dcc", "servo"))
    parser.add_argument("--steps", type=int, default=5000, help="lockstep steps fed to the corner")
    parser.add_argument("--warmup", type=int, default=300, help="first steps not measured")
    parser.add_argument("--repeat", type=int, default=1, help="runs, each with a new corner process")
    parser.add_argument("--telemetry", action="store_true", help="a reader on the corner's telemetry (as a recorder)")
    args = parser.parse_args(argv)
    if not 0 <= args.warmup < args.steps:
        parser.error(f"--warmup {args.warmup}: from 0 to --steps - 1")
    config, samples, references, currents = inputs(args.mode, args.steps)
    for _ in range(args.repeat):
        r = run_once(args.mode, samples, references, currents, config, telemetry=args.telemetry, warmup=args.warmup)
        total = sum(r["cpu_us"].values())
        split = ", ".join(f"{n} {v:.1f}" for n, v in sorted(r["cpu_us"].items(), key=lambda kv: -kv[1]) if v >= 0.05)
        print(f"corner {args.mode}{' +telemetry' if args.telemetry else ''}: {total:.1f} us CPU per step "
              f"({split}); main thread slept {r['wakeups']:.2f} times per step; {r['steps_per_s']:.0f} steps/s; "
              f"answers bit-identical; exit {r['exit']}; "
              f"load average {_load()}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
