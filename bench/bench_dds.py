"""Print what one DDS delivery costs on this machine, the figure that bounds the lockstep graph.

Measures, with the graph's own QoS (CONTROL_QOS) and localhost discovery on a claimed domain:
``publish()`` of a ValveCommand with no subscriber and with one subscriber in another process,
and the ping-pong round trip to that process (wall time and the pinging process's CPU time).
Then it counts the deliveries one lockstep step needs on the DCC and the M-PID graph and
prints the CPU those deliveries cost at the measured rate.

Run alone: ``.venv/bin/python bench/bench_dds.py [--messages N] [--transport SHM|UDPv4] [--depth N]``. Figures are relative: the
two cores are shared, and on a virtual machine a cross-process wake-up is dear.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from copy import copy

PONG_IDLE_EXIT_S = 3.0


def _node_loop(role: str, messages: int, depth: int) -> int:
    import rclpy  # noqa: PLC0415
    from rclpy.experimental import EventsExecutor  # noqa: PLC0415
    from vehicle_dcc_msgs.msg import ValveCommand  # noqa: PLC0415

    from vehicle_dcc.ros.nodes.common import CONTROL_QOS  # noqa: PLC0415

    qos = copy(CONTROL_QOS)
    qos.depth = depth
    rclpy.init()
    node = rclpy.create_node(f"bench_dds_{role}")
    executor = EventsExecutor()
    executor.add_node(node)
    received = [0]
    if role == "pong":
        pub = node.create_publisher(ValveCommand, "bench_dds/pong", qos)
        last = [time.monotonic() + 30.0]  # generous first wait: the pinger may still be starting

        def echo(msg):
            received[0] += 1
            last[0] = time.monotonic()
            pub.publish(msg)

        node.create_subscription(ValveCommand, "bench_dds/ping", echo, qos)
        while time.monotonic() - last[0] < PONG_IDLE_EXIT_S:
            executor.spin_once(timeout_sec=0.05)
        rclpy.shutdown()
        return 0

    silent = node.create_publisher(ValveCommand, "bench_dds/nobody", qos)
    msg = ValveCommand()
    started = time.perf_counter()
    for k in range(messages):
        msg.step = k
        silent.publish(msg)
    unsubscribed_us = 1e6 * (time.perf_counter() - started) / messages

    pub = node.create_publisher(ValveCommand, "bench_dds/ping", qos)
    node.create_subscription(ValveCommand, "bench_dds/pong",
                             lambda _m: received.__setitem__(0, received[0] + 1), qos)
    deadline = time.monotonic() + 60.0
    while received[0] == 0:  # until the first echo: both directions matched
        if time.monotonic() > deadline:
            print("bench_dds: the pong process never answered", file=sys.stderr)
            return 1
        pub.publish(ValveCommand(step=0))
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
    time.sleep(0.5)
    for _ in range(50):
        executor.spin_once(timeout_sec=0.0)
    received[0] = 0
    publish_s = 0.0
    wall0, cpu0 = time.monotonic(), time.process_time()
    for k in range(messages):
        msg.step = k
        a = time.perf_counter()
        pub.publish(msg)
        publish_s += time.perf_counter() - a
        while received[0] <= k:
            executor.spin_once(timeout_sec=1.0)
    wall, cpu = time.monotonic() - wall0, time.process_time() - cpu0
    subscribed_us = 1e6 * publish_s / messages
    print(f"publish(ValveCommand): {unsubscribed_us:.1f} us with no subscriber, {subscribed_us:.1f} us with one "
          f"in another process ({subscribed_us / unsubscribed_us:.1f}x)")
    print(f"round trip: {1e6 * wall / messages:.0f} us wall, {1e6 * cpu / messages:.0f} us CPU of the pinging "
          f"process (one publish, one receive)")
    # The pinger's CPU per round trip is one send plus one receipt (with the executor wake-up around it):
    # the CPU one delivery costs the two processes together, taken as the price of every delivery.
    per_delivery_us = 1e6 * cpu / messages
    graphs = {
        # /clock to 6 corners + the orchestrator, 6 pressure + 6 stroke samples, 6 valve answers
        "dcc": 7 + 12 + 6,
        # the same, plus the IMU to the M-PID node and its 6 stroke references
        "mpid": 7 + 1 + 12 + 6 + 6,
    }
    for name, deliveries in graphs.items():
        cpu_us = deliveries * per_delivery_us
        best_steps_s = 2e6 / cpu_us  # two cores, nothing but deliveries, perfect overlap
        print(f"lockstep {name}: {deliveries} deliveries per step, about {cpu_us * 1e-3:.2f} ms of CPU per step for "
              f"them alone; on 2 cores at most {best_steps_s:.0f} steps/s ({best_steps_s / 250.0:.1f}x real time "
              "at 4 ms) before any Python work")
    rclpy.shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--messages", type=int, default=3000, help="round trips to time (default 3000)")
    parser.add_argument("--transport", choices=("DEFAULT", "SHM", "UDPv4"), default="DEFAULT",
                        help="Fast DDS builtin transports (FASTDDS_BUILTIN_TRANSPORTS); the graph uses DEFAULT")
    parser.add_argument("--depth", type=int, default=200, help="QoS history depth (the graph's is 200)")
    parser.add_argument("--role", choices=("ping", "pong"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.messages < 100:
        parser.error(f"--messages = {args.messages}: give at least 100")
    if args.depth < 1:
        parser.error(f"--depth = {args.depth}: give at least 1")
    if args.role:
        return _node_loop(args.role, args.messages, args.depth)

    from vehicle_dcc.ros.env import DomainClaim, isolated_environment  # noqa: PLC0415

    with DomainClaim() as claim:
        env = isolated_environment(claim.domain_id)
        if args.transport != "DEFAULT":
            env["FASTDDS_BUILTIN_TRANSPORTS"] = args.transport
        print(f"transport {args.transport}, depth {args.depth}, {args.messages} round trips", flush=True)
        common = ["--messages", str(args.messages), "--depth", str(args.depth)]
        pong = subprocess.Popen([sys.executable, __file__, "--role", "pong", *common], env=env)
        try:
            return subprocess.run([sys.executable, __file__, "--role", "ping", *common], env=env,
                                  check=False).returncode
        finally:
            pong.wait(timeout=60)


if __name__ == "__main__":
    raise SystemExit(main())
