"""Per-run network namespaces, for real (the test host runs as root): creation, isolation from the
caller's interfaces, removal on success and on error, and DDS across two namespaces over UDP only."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from vehicle_dcc.bus import netns
from vehicle_dcc.errors import GraphError

from proc_guard import run_guarded

HELPER = Path(__file__).with_name("xns_pubsub.py")
UDP_LISTENER = (
    "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(('0.0.0.0', 47999));"
    " s.settimeout(10); data, peer = s.recvfrom(100); print(data.decode(), 'from', peer[0])")
UDP_SENDER = ("import socket; socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b'hello', ('{address}', 47999));"
              " import time; time.sleep(0.1)")


def _root_links() -> list[str]:
    out = subprocess.run(["ip", "-br", "link"], capture_output=True, text=True, check=True).stdout
    return sorted(line.split()[0] for line in out.splitlines())


def test_namespaces_exist_inside_and_are_gone_after_without_touching_the_callers_links():
    assert netns.available() is None, netns.available()
    links_before = _root_links()
    with netns.NetnsTopology(["plant", "l1", "r1"]) as topo:
        names = set(netns.list_namespaces())
        assert {topo.bus_namespace, topo.namespace("plant"), topo.namespace("l1"), topo.namespace("r1")} <= names
        assert all(n.startswith(topo.run_id) for n in topo.namespaces)
        assert _root_links() == links_before  # bridge and veth ends live only in the run's namespaces
        inside = subprocess.run(topo.exec_prefix("l1") + ["ip", "-4", "-o", "addr"], capture_output=True,
                                text=True, check=True).stdout
        assert "10.77.0.2/24" in inside and "eth0" in inside
        route = subprocess.run(topo.exec_prefix("r1") + ["ip", "route", "show", "224.0.0.0/4"],
                               capture_output=True, text=True, check=True).stdout
        assert "dev eth0" in route
        # One UDP datagram from plant to r1 proves the bridge forwards between hosts (no ping here).
        listener = subprocess.Popen(topo.exec_prefix("r1") + [sys.executable, "-c", UDP_LISTENER],
                                    stdout=subprocess.PIPE, text=True)
        try:
            for _ in range(50):
                subprocess.run(topo.exec_prefix("plant") + [sys.executable, "-c", UDP_SENDER.format(
                    address=topo.address("r1"))], check=True)
                if listener.poll() is not None:
                    break
            out, _ = listener.communicate(timeout=10)
        finally:
            if listener.poll() is None:
                listener.kill()
                listener.wait()
        assert out.strip() == "hello from 10.77.0.1"
        created = topo.namespaces
    assert not set(created) & set(netns.list_namespaces())
    assert _root_links() == links_before


def test_two_runs_get_distinct_names():
    with netns.NetnsTopology(["h"], link=False) as a, netns.NetnsTopology(["h"], link=False) as b:
        assert a.namespace("h") != b.namespace("h")


def test_namespaces_are_removed_when_the_body_raises():
    with pytest.raises(RuntimeError, match="boom"):
        with netns.NetnsTopology(["a", "b"]) as topo:
            created = topo.namespaces
            raise RuntimeError("boom")
    assert not set(created) & set(netns.list_namespaces())


def test_a_failing_setup_leaves_nothing_behind(monkeypatch):
    real_ip = netns._ip
    made: list[str] = []

    def failing_ip(*args, check=True):
        if args[:2] == ("netns", "add"):
            made.append(args[2])
        if "route" in args:
            raise GraphError("injected failure")
        return real_ip(*args, check=check)

    monkeypatch.setattr(netns, "_ip", failing_ip)
    with pytest.raises(GraphError, match="injected"):
        with netns.NetnsTopology(["a", "b"]):
            pass
    assert made and not set(made) & set(netns.list_namespaces())


@pytest.mark.parametrize("hosts", [[], ["Bad"], ["a", "a"], ["bus"], ["x" * 21]])
def test_bad_host_names_are_refused_before_anything_is_created(hosts):
    with pytest.raises(GraphError, match="network namespaces"):
        netns.NetnsTopology(hosts)


def test_stale_namespaces_of_dead_runs_are_recognised_and_only_those():
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = f"{netns.NAME_PREFIX}-{dead.pid}-abcdef-x"
    subprocess.run(["ip", "netns", "add", stale], check=True)
    try:
        with netns.NetnsTopology(["live"], link=False) as topo:
            removed = netns.remove_stale()
            assert stale in removed
            assert topo.namespace("live") in netns.list_namespaces()  # our own pid is alive
    finally:
        subprocess.run(["ip", "netns", "del", stale], capture_output=True)
    assert stale not in netns.list_namespaces()


def _run_pair(topo, pub_host, sub_host, count, env):
    """Publisher and subscriber at once, each under the CPU-time hang guard (test/proc_guard.py), not a
    wall-clock timeout: a starved pair on a busy machine is slow, not hung."""
    argv = {role: topo.exec_prefix(host) + [sys.executable, str(HELPER), role, str(count)]
            for role, host in (("sub", sub_host), ("pub", pub_host))}
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = {role: pool.submit(run_guarded, a, env=env) for role, a in argv.items()}
        done = {role: run.result() for role, run in runs.items()}
    assert done["pub"].returncode == 0, done["pub"].stderr
    assert done["sub"].returncode == 0, done["sub"].stderr
    return json.loads(done["sub"].stdout.strip().splitlines()[-1])


def test_custom_message_crosses_two_namespaces_over_udp_and_the_counters_see_it():
    env = netns.wire_environment(os.environ)
    count = 100
    with netns.NetnsTopology(["central", "l1"]) as topo:
        before = topo.counters()
        received = _run_pair(topo, "central", "l1", count, env)
        delta = netns.counter_delta(before, topo.counters())
    assert [r[0] for r in received] == list(range(count))
    assert received[5] == [5, 5e-3, [5, 7, 9], "l1"]
    # Each StrokeReference sample is > 80 bytes of CDR plus RTPS/UDP/IP/Ethernet headers, and it
    # travelled central -> l1 over eth0: the sender's transmit counter must hold at least that.
    assert delta["central"].tx_bytes > count * 80
    assert delta["l1"].rx_bytes > count * 80
    assert netns.total_tx_bytes(delta.values()) == delta["central"].tx_bytes + delta["l1"].tx_bytes


def test_udp_only_profile_moves_data_off_shared_memory():
    # One namespace, loopback only: with shared memory the samples would bypass lo entirely.
    count = 100
    env_udp = netns.wire_environment(os.environ)
    env_default = {k: v for k, v in env_udp.items() if "PROFILES_FILE" not in k}
    packets = {}
    for label, env in (("udp", env_udp), ("default", env_default)):
        with netns.NetnsTopology(["host"], link=False) as topo:
            before = topo.counters()
            received = _run_pair(topo, "host", "host", count, env)
            packets[label] = netns.counter_delta(before, topo.counters())["host"].tx_packets
        assert len(received) == count
    assert packets["udp"] >= count  # at least one datagram per sample
    assert packets["default"] < packets["udp"] - count / 2
