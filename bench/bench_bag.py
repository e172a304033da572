"""Recording at full rate: every topic at 250 Hz through the real recorder, messages written vs published.

One publisher process publishes, per 4 ms period, the 6 corners' pressure, stroke, valve current and
telemetry, the IMU and /clock (26 topics, 6500 msg/s); the recorder process under test records them
from raw subscriptions. Afterwards the bag is read back and counted. Prints one line per figure.

    .venv/bin/python bench/bench_bag.py                      # 60 s, standalone recorder, EventsExecutor
    .venv/bin/python bench/bench_bag.py --executor single    # SingleThreadedExecutor with publish times
    .venv/bin/python bench/bench_bag.py --recorder imu_logger --duration 20
"""
from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vehicle_dcc.ros.env import isolated_environment, pick_domain_id  # noqa: E402

PUBLISHER = r"""
import json, sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeState, ValveCommand
duration, rate, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
corners = ["l1", "r1", "l2", "r2", "l3", "r3"]
rclpy.init()
node = rclpy.create_node("bench_publisher")
qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
pubs = []
for c in corners:
    for role, cls in (("pressure", ChamberPressures), ("stroke", StrokeState), ("valve_current", ValveCommand),
                      ("telemetry", CornerTelemetry)):
        pubs.append((f"/corner/{c}/{role}", node.create_publisher(cls, f"/corner/{c}/{role}", qos), cls()))
pubs.append(("/imu", node.create_publisher(Imu, "/imu", qos), Imu()))
pubs.append(("/clock", node.create_publisher(Clock, "/clock", qos), Clock()))
deadline = time.monotonic() + 30
while any(p.get_subscription_count() < 1 for _, p, _ in pubs) and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)
counts = {t: 0 for t, _, _ in pubs}
steps = int(duration * rate)
start = time.perf_counter()
late = 0
for k in range(steps):
    sec, nsec = divmod(int(k * 1e9 / rate), 1_000_000_000)
    for topic, pub, msg in pubs:
        if hasattr(msg, "step"):
            msg.step = k
        if hasattr(msg, "header"):
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        else:
            msg.clock.sec, msg.clock.nanosec = sec, nsec
        pub.publish(msg)
        counts[topic] += 1
    due = start + (k + 1) / rate
    if time.perf_counter() > due:
        late += 1
    while time.perf_counter() < due:
        time.sleep(0.0003)
wall = time.perf_counter() - start
time.sleep(2.0)
json.dump({"published": counts, "wall_s": wall, "late_periods": late, "periods": steps}, open(out, "w"))
node.destroy_node()
rclpy.shutdown()
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of publishing (default 60)")
    parser.add_argument("--rate", type=float, default=250.0, help="Hz per topic (default 250)")
    parser.add_argument("--executor", choices=("single", "events"), default="events",
                        help="standalone recorder executor (default events; single stores publish times, drops at full rate)")
    parser.add_argument("--recorder", choices=("recording", "imu_logger"), default="recording",
                        help="recording: python -m vehicle_dcc.ros.nodes.recording; imu_logger: the graph's logger node")
    parser.add_argument("--keep", type=Path, default=None, help="record into this directory and keep it")
    args = parser.parse_args()

    env = isolated_environment(pick_domain_id())
    work = Path(tempfile.mkdtemp(prefix="bench_bag_"))
    bag = args.keep or work / "bench"
    stats_file, pub_file = work / "recorder_stats.json", work / "published.json"
    topics = [f"/corner/{c}/{r}" for c in ("l1", "r1", "l2", "r2", "l3", "r3")
              for r in ("pressure", "stroke", "valve_current", "telemetry")] + ["/imu", "/clock"]
    if args.recorder == "recording":
        cmd = [sys.executable, "-m", "vehicle_dcc.ros.nodes.recording", str(bag), "--topics", *topics,
               "--executor", args.executor, "--stats-file", str(stats_file)]
    else:
        cmd = [sys.executable, "-m", "vehicle_dcc.ros.nodes.imu_logger", "--ros-args", "-p", f"output:={bag}",
               "-p", f"stats_file:={stats_file}", "-p", "scenario:=bench", "-p", "controller:=dcc"]
    recorder = subprocess.Popen(cmd, env=env)
    cpu_before = None
    try:
        import psutil  # noqa: PLC0415

        proc = psutil.Process(recorder.pid)
        time.sleep(2.0)
        cpu_before = proc.cpu_times()
        subprocess.run([sys.executable, "-c", PUBLISHER, str(args.duration), str(args.rate), str(pub_file)],
                       env=env, check=True, timeout=args.duration + 120)
        cpu_after = proc.cpu_times()
    finally:
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(timeout=60)
    published = json.loads(pub_file.read_text())
    stats = json.loads(stats_file.read_text())
    per_topic = stats["topics"] if "topics" in stats else stats

    from vehicle_dcc.recording import BagReader  # noqa: PLC0415

    reader = BagReader(bag)
    in_bag = {t: reader.topics[t].message_count if t in reader.topics else 0 for t in topics}
    total_pub = sum(published["published"].values())
    total_rx = sum(per_topic.get(t, {}).get("received", 0) for t in topics)
    total_bag = sum(in_bag.values())
    worst = min(topics, key=lambda t: in_bag[t] - published["published"][t])
    cpu_s = (cpu_after.user + cpu_after.system) - (cpu_before.user + cpu_before.system)
    size = sum(f.stat().st_size for f in reader.files)
    print(f"bench_bag: recorder={args.recorder} executor={args.executor if args.recorder == 'recording' else 'node'}"
          f" topics={len(topics)} rate={args.rate:g} Hz duration={args.duration:g} s")
    print(f"  published            {total_pub} messages ({total_pub / published['wall_s']:.0f} msg/s, "
          f"{published['late_periods']} of {published['periods']} periods late)")
    print(f"  received by recorder {total_rx}")
    print(f"  written to bag       {total_bag}  (read back from the MCAP summary)")
    print(f"  dropped              {total_pub - total_bag}  (worst topic {worst}: "
          f"{published['published'][worst] - in_bag[worst]})")
    print(f"  recorder CPU         {cpu_s:.1f} s over {published['wall_s']:.1f} s = "
          f"{100 * cpu_s / published['wall_s']:.0f} % of one core")
    print(f"  bag size             {size / 1e6:.1f} MB ({size / max(total_bag, 1):.0f} B/message, zstd chunks)")
    if not args.keep:
        import shutil  # noqa: PLC0415

        shutil.rmtree(work, ignore_errors=True)
    return 0 if total_pub == total_bag else 1


if __name__ == "__main__":
    sys.exit(main())
