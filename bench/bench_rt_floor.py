"""Print the floor of the real-time graph's sensor-to-command latency on this machine: the graph with
every node's work taken out.

One sender stands in for the plant and N responder processes for the corners. They use the graph's own
messages, QoS and data path: each period (4 ms, an absolute clock) the sender publishes every
responder's pressure and stroke sample as packed bytes (``nodes.wire``) with its main thread raised
above the responders (``rt_sched.PLANT_SENDING_PRIORITY``), then waits in a wait set for the answers;
a responder waits in a wait set for its stroke sample, takes both samples raw and answers at once with
a packed ValveCommand, with no control law, no bookkeeping and no telemetry. Everything runs under the
graph's SCHED_FIFO priorities (``rt_sched.PRIORITIES``, applied once the graph is up). Each answer is
timed as the plant times it (``latency_from_own_sample_s``): from when its responder's samples went
out to when the sender's Python thread has the answer.

What it separates: the part of a real-time step's latency that no change inside a node removes (two
deliveries through Fast DDS and rclpy, the thread hand-overs they cost on this virtual machine, and N
answers queueing on two CPUs) from what the plant and the corners add. With ``--responders 1`` it is a
single round trip. ``--pipe`` also times the bare operating-system hand-over under the same FIFO
priority: a one-byte pipe ping-pong between two processes, on two CPUs and on one.

Run alone: ``.venv/bin/python bench/bench_rt_floor.py [--responders N] [--duration S] [--busy-loops N]
[--pipe]``. The machine is shared: the load average, and the CPU time the hypervisor stole during the
run, are printed with the figures.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

PERIOD_S = 0.004          # the graph's control period
RESPONDER_IDLE_EXIT_S = 3.0
START_TIMEOUT_S = 60.0


def _topics(index: int) -> tuple[str, str, str]:
    base = f"bench_rt_floor/c{index}"
    return f"{base}/pressure", f"{base}/stroke", f"{base}/valve_current"


def _wait_set(node, subscriptions: int):
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy  # noqa: PLC0415
    return _rclpy.WaitSet(subscriptions, 0, 0, 0, 0, 0, node.context.handle)


def _responder(index: int) -> int:
    import rclpy  # noqa: PLC0415
    from vehicle_dcc_msgs.msg import ChamberPressures, StrokeState, ValveCommand  # noqa: PLC0415

    from vehicle_dcc.ros import rt_sched  # noqa: PLC0415
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS, NEWEST_SAMPLE_QOS  # noqa: PLC0415
    from vehicle_dcc.ros.nodes.wire import read_sensor_values, valve_packer  # noqa: PLC0415

    pressure_topic, stroke_topic, valve_topic = _topics(index)
    rclpy.init()
    node = rclpy.create_node(f"bench_rt_floor_responder_{index}")
    noop = lambda _msg: None  # noqa: E731 (taken by hand from the wait set, never called)
    pressure = node.create_subscription(ChamberPressures, pressure_topic, noop, NEWEST_SAMPLE_QOS, raw=True)
    stroke = node.create_subscription(StrokeState, stroke_topic, noop, NEWEST_SAMPLE_QOS, raw=True)
    valve = node.create_publisher(ValveCommand, valve_topic, CONTROL_QOS)
    pack = valve_packer(f"c{index}")
    take_pressure, take_stroke = pressure.handle.take_message, stroke.handle.take_message
    ws = _wait_set(node, 1)
    applied = False
    last = time.monotonic() + START_TIMEOUT_S  # generous first wait: the sender may still be starting
    while time.monotonic() - last < RESPONDER_IDLE_EXIT_S:
        ws.clear_entities()
        ws.add_subscription(stroke.handle)
        ws.wait(100_000_000)
        taken = None
        while (sample := take_pressure(ChamberPressures, True)) is not None:
            taken = sample
        while (sample := take_stroke(StrokeState, True)) is not None:
            taken = sample
        if taken is None:
            continue
        step, sec, nanosec, _a, _b = read_sensor_values(taken[0])
        if not applied:  # once the graph is up, as the corners do (never at start: rt_sched)
            applied = True
            rt_sched.apply(rt_sched.PRIORITIES["corner"])
        valve.publish(pack(step, sec, nanosec, 0.0, False, False, 0))
        last = time.monotonic()
    rclpy.shutdown()
    return 0


def _sender(responders: int, duration_s: float) -> int:
    import numpy as np  # noqa: PLC0415
    import rclpy  # noqa: PLC0415
    from vehicle_dcc_msgs.msg import ChamberPressures, StrokeState, ValveCommand  # noqa: PLC0415

    from vehicle_dcc.ros import rt_sched  # noqa: PLC0415
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS, CONTROL_READER_QOS  # noqa: PLC0415
    from vehicle_dcc.ros.nodes.wire import read_valve_answer, step_2f_packer  # noqa: PLC0415

    rclpy.init()
    node = rclpy.create_node("bench_rt_floor_sender")
    noop = lambda _msg: None  # noqa: E731
    sensors, answers, packers = [], [], []
    for i in range(responders):
        pressure_topic, stroke_topic, valve_topic = _topics(i)
        sensors.append((node.create_publisher(ChamberPressures, pressure_topic, CONTROL_QOS),
                        node.create_publisher(StrokeState, stroke_topic, CONTROL_QOS)))
        answers.append(node.create_subscription(ValveCommand, valve_topic, noop, CONTROL_READER_QOS, raw=True))
        packers.append(step_2f_packer(f"c{i}"))
    deadline = time.monotonic() + START_TIMEOUT_S
    while not all(p.get_subscription_count() and s.get_subscription_count() for p, s in sensors) or \
            not all(a.get_publisher_count() for a in answers):
        if time.monotonic() > deadline:
            print("bench_rt_floor: the responders never matched", file=sys.stderr)
            return 1
        time.sleep(0.05)
    ws = _wait_set(node, responders)
    takes = [a.handle.take_message for a in answers]
    pointers = [a.handle.pointer for a in answers]

    def step(k: int, until: float, sent: list[float], got: list[float]) -> None:
        """Send step k's samples, then take answers to k until every responder answered or ``until``."""
        sec, nanosec = divmod(k * 4_000_000, 1_000_000_000)
        for i, (pressure_pub, stroke_pub) in enumerate(sensors):
            pressure_pub.publish(packers[i](k, sec, nanosec, 1.0e5, 2.0e5))
            stroke_pub.publish(packers[i](k, sec, nanosec, 0.0, 0.0))
            sent[i] = time.monotonic()
        if sending:  # back below the responders, which the samples woke (as the plant's lower_after_sending)
            rt_sched.set_thread_priority(rt_sched.PRIORITIES["plant"])
        pending = set(range(responders))
        while pending:
            remaining = until - time.monotonic()
            if remaining <= 0.0:
                return
            ws.clear_entities()
            for i in pending:
                ws.add_subscription(answers[i].handle)
            ws.wait(int(remaining * 1e9))
            ready = ws.get_ready_entities("subscription")
            for i in list(pending):
                if pointers[i] not in ready:
                    continue
                while (taken := takes[i](ValveCommand, True)) is not None:
                    if read_valve_answer(taken[0]).step == k:
                        got[i] = time.monotonic()
                        pending.discard(i)

    sending = False  # whether the sending priority was granted (then step() lowers it after each sending)
    sent, got = [0.0] * responders, [0.0] * responders
    # The start handshake (as the plant's step 0): repeated until every responder answered, then the
    # scheduling, then a second of warm-up steps that are not timed.
    warm = 0
    while True:
        step(0, time.monotonic() + 0.05, sent, got)
        if all(got):
            break
        warm += 1
        if warm > START_TIMEOUT_S / 0.05:
            print("bench_rt_floor: the responders never answered", file=sys.stderr)
            return 1
    report = rt_sched.apply(rt_sched.PRIORITIES["plant"])
    if not report["applied"]:
        print(f"bench_rt_floor: SCHED_FIFO refused ({report['error']}); the figures are not real-time ones",
              file=sys.stderr)
    elif rt_sched.set_thread_priority(rt_sched.PLANT_SENDING_PRIORITY) is None:
        sending = True
        rt_sched.set_thread_priority(rt_sched.PRIORITIES["plant"])
    warm_steps = round(1.0 / PERIOD_S)
    steps = warm_steps + round(duration_s / PERIOD_S)
    latencies = np.full((steps, responders), np.nan)
    missed = 0
    stolen0 = rt_sched.stolen_s()
    start = time.monotonic() + 0.1
    for k in range(1, steps + 1):
        begin, end = start + (k - 1) * PERIOD_S, start + k * PERIOD_S
        while (left := begin - time.monotonic()) > 0:
            time.sleep(left)
        got = [0.0] * responders
        if sending:  # above the responders while the samples go out (the plant's raise_for_sending)
            rt_sched.set_thread_priority(rt_sched.PLANT_SENDING_PRIORITY)
        step(k, end, sent, got)
        if k > warm_steps:
            missed += not all(got)
            latencies[k - 1] = [g - s if g else np.nan for g, s in zip(got, sent)]
    stolen1 = rt_sched.stolen_s()
    timed = latencies[warm_steps:]
    values = timed[np.isfinite(timed)] * 1e3
    q = {p: float(np.percentile(values, p)) for p in (50, 90, 99)}
    stolen = f"{(stolen1 - stolen0) * 1e3:.0f} ms" if stolen0 is not None and stolen1 is not None else "unknown"
    print(f"floor, {responders} responders, {duration_s:.0f} s at {PERIOD_S * 1e3:.0f} ms: latency from each "
          f"responder's own sample [ms] p50 {q[50]:.2f} p90 {q[90]:.2f} p99 {q[99]:.2f} max {values.max():.2f}; "
          f"steps with an answer missing {missed} of {len(timed)} ({100.0 * missed / len(timed):.2f} %); "
          f"SCHED_FIFO {'applied' if report['applied'] else 'refused'}; stolen {stolen}; "
          f"load average {'/'.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    rclpy.shutdown()
    return 0


def _pipe_pingpong(same_cpu: bool, rounds: int = 5000, gap_s: float = 0.001) -> str:
    """The bare hand-over: one byte to another process and back over two pipes, both at the corners'
    SCHED_FIFO priority, pinned to CPUs 0 and 1 (or both to 0), ``gap_s`` apart. Run in a process of its
    own (``--role pipe``), which it leaves under SCHED_FIFO."""
    from vehicle_dcc.ros import rt_sched  # noqa: PLC0415

    to_child, from_parent = os.pipe()
    to_parent, from_child = os.pipe()
    pid = os.fork()
    if pid == 0:  # the echo
        try:
            os.sched_setaffinity(0, {0 if same_cpu else 1})
            rt_sched.apply(rt_sched.PRIORITIES["corner"])
            for _ in range(rounds):
                os.write(from_child, os.read(to_child, 1))
        finally:
            os._exit(0)
    os.sched_setaffinity(0, {0})
    report = rt_sched.apply(rt_sched.PRIORITIES["corner"])
    trips = []
    for _ in range(rounds):
        time.sleep(gap_s)
        t0 = time.perf_counter()
        os.write(from_parent, b"x")
        os.read(to_parent, 1)
        trips.append(time.perf_counter() - t0)
    os.waitpid(pid, 0)
    if not report["applied"]:
        return f"pipe hand-over: SCHED_FIFO refused ({report['error']})"
    trips.sort()
    half = [t / 2 * 1e6 for t in trips]
    where = "one CPU" if same_cpu else "two CPUs"
    return (f"pipe hand-over between two processes on {where}, {gap_s * 1e3:.0f} ms apart: one way [us] "
            f"p50 {half[rounds // 2]:.1f} p90 {half[rounds * 9 // 10]:.1f} p99 {half[rounds * 99 // 100]:.1f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--responders", type=int, default=6, help="stand-ins for the corners (default 6: 3 axles)")
    parser.add_argument("--duration", type=float, default=20.0, help="timed seconds after 1 s of warm-up [s]")
    parser.add_argument("--busy-loops", type=int, default=1,
                        help="ordinary busy loops beside the run, as the real-time targets ask (default 1)")
    parser.add_argument("--pipe", action="store_true", help="also time the bare pipe hand-over first")
    parser.add_argument("--role", choices=("sender", "responder", "pipe"), help=argparse.SUPPRESS)
    parser.add_argument("--index", type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument("--one-cpu", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role == "responder":
        return _responder(args.index)
    if args.role == "sender":
        return _sender(args.responders, args.duration)
    if args.role == "pipe":
        print(_pipe_pingpong(args.one_cpu), flush=True)
        return 0
    if not 1 <= args.responders <= 24:
        parser.error(f"--responders = {args.responders}: give 1 to 24")
    if not 1.0 <= args.duration <= 600.0:
        parser.error(f"--duration = {args.duration} s: give 1 to 600 s")
    if args.busy_loops < 0:
        parser.error(f"--busy-loops = {args.busy_loops}: give 0 or more")

    from vehicle_dcc.ros.env import DomainClaim, isolated_environment  # noqa: PLC0415

    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy_loops)]
    try:
        if args.pipe:
            for one_cpu in ([], ["--one-cpu"]):
                subprocess.run([sys.executable, __file__, "--role", "pipe", *one_cpu], check=True)
        with DomainClaim() as claim:
            env = isolated_environment(claim.domain_id)
            children = [subprocess.Popen([sys.executable, __file__, "--role", "responder", "--index", str(i)],
                                         env=env) for i in range(args.responders)]
            try:
                return subprocess.run([sys.executable, __file__, "--role", "sender", "--responders",
                                       str(args.responders), "--duration", str(args.duration)], env=env,
                                      check=False).returncode
            finally:
                for child in children:  # each leaves RESPONDER_IDLE_EXIT_S after the last sample
                    try:
                        child.wait(timeout=START_TIMEOUT_S)
                    except subprocess.TimeoutExpired:
                        child.kill()
                        child.wait()
    finally:
        for loop in busy:
            loop.kill()
            loop.wait()


if __name__ == "__main__":
    raise SystemExit(main())
