"""This repository in a colcon workspace, built with the wheel toolchain, runs from its install space.

What a ROS 2 user does, with nothing patched by hand: a scratch workspace with the repository under
src/, `colcon build` (and, in a second workspace, `colcon build --symlink-install`) with the colcon
of the project's venv, then `source install/setup.bash` and the nodes started from the install space
for a short lockstep run. The commands are the ones docs/workspace.md's "Use it in a ROS 2 workspace" shows.

Run by `make colcon-check` (not by `make test`; .ci/run calls both). The session's conftest claims a
ROS_DOMAIN_ID and keeps discovery on localhost; every process here inherits that.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)
CORNERS = ("l1", "r1", "l2", "r2", "l3", "r3")
RUN_STEPS = 100  # 0.4 s at the 4 ms control period

# docs/workspace.md "Use it in a ROS 2 workspace", step 3, verbatim.
RUN_SCRIPT = """
source install/setup.bash
share=$(python -c "from ament_index_python.packages import get_package_share_directory as g; print(g('vehicle_dcc'))")
sed 's/^duration_s: .*/duration_s: 0.4/' $share/config/scenarios/bump10.yaml > bump10_short.yaml
mkdir -p run
for corner in l1 r1 l2 r2 l3 r3; do
  install/vehicle_dcc/lib/vehicle_dcc/corner_controller --ros-args -p corner:=$corner -p mode:=dcc \\
    -p use_sim_time:=true -p run_steps:=100 > run/corner_$corner.log 2>&1 &
done
install/vehicle_dcc/lib/vehicle_dcc/plant_sim --ros-args -p scenario:=$PWD/bump10_short.yaml \\
  -p controller:=dcc -p clock_subscribers:=6 -p result_path:=$PWD/run/result > run/plant.log 2>&1
echo "plant_sim exited $?"
kill $(jobs -p)
for pid in $(jobs -p); do wait $pid; echo "corner exited $?"; done
"""


def _user_environment() -> dict[str, str]:
    """A shell with the project's venv activated (the underlay, as /opt/ros/jazzy would be) and
    nothing else of ROS set: no AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH or PYTHONPATH."""
    # _ROS_WHEELS_BOOTSTRAP_COMPLETE: this pytest process was re-executed by the wheels' bootstrap hook
    # with LD_LIBRARY_PATH set; a fresh shell has neither, and its python does that step itself.
    env = {k: v for k, v in os.environ.items()
           if k not in ("AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH",
                        "LD_LIBRARY_PATH", "PYTHONHOME", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")}
    env["VIRTUAL_ENV"] = str(VENV)
    env["PATH"] = f"{VENV / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def _bash(script: str, cwd: Path, *, timeout: float) -> subprocess.CompletedProcess:
    """Run script in bash, in its own process group: on a timeout or an error here the whole group
    (nodes started in the background included) is killed, so nothing outlives the test."""
    proc = subprocess.Popen(["bash", "-c", script], cwd=cwd, env=_user_environment(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        # Seen once (2026-12-17, a fresh clone's colcon-check): a corner printed its totals on SIGTERM and
        # then spun at 98 % CPU instead of exiting. Not reproduced in 14 runs; the next one says where it hung.
        raise AssertionError(f"timed out after {timeout} s; still running:\n{_where_they_hang(proc.pid)}") from None
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _where_they_hang(group: int) -> str:
    """Each process of the group still alive: its command line, its threads' names, states and CPU ticks,
    and their stacks (gdb, where it may attach; bounded)."""
    found = subprocess.run(["pgrep", "-g", str(group)], capture_output=True, text=True).stdout.split()
    lines = []
    for pid in found:
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            lines.append(f"pid {pid}: {command[:300]}")
            for task in sorted(Path(f"/proc/{pid}/task").iterdir()):
                fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
                lines.append(f"  thread {task.name} {(task / 'comm').read_text().strip()}: state {fields[0]}, "
                             f"utime+stime {int(fields[11]) + int(fields[12])} ticks")
        except OSError:
            continue
        try:
            stacks = subprocess.run(["gdb", "-batch", "-p", pid, "-ex", "thread apply all bt 12"],
                                    capture_output=True, text=True, timeout=30).stdout
            lines.append(stacks[-6000:])
        except (OSError, subprocess.TimeoutExpired) as err:
            lines.append(f"  no stacks: {err}")
    return "\n".join(lines) or "(nothing)"


def _checkout_into(src: Path) -> None:
    """The repository's tracked and not-ignored files (what a clone of this tree holds), symlinks kept."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           check=True, capture_output=True).stdout
    existing = b"\0".join(f for f in files.split(b"\0") if f and os.path.lexists(ROOT / os.fsdecode(f)))
    src.mkdir(parents=True)
    pack = subprocess.Popen(["tar", "--null", "-T", "-", "-cf", "-"], cwd=ROOT, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE)
    unpack = subprocess.Popen(["tar", "-xf", "-"], cwd=src, stdin=pack.stdout)
    pack.stdout.close()
    pack.communicate(existing)
    assert unpack.wait() == 0 and pack.returncode == 0


@pytest.fixture(scope="module", params=["colcon build", "colcon build --symlink-install"])
def workspace(request, tmp_path_factory):
    """A fresh workspace per build kind (ament_cmake cannot turn a plain build tree into a symlinked one)."""
    ws = tmp_path_factory.mktemp("ws")
    _checkout_into(ws / "src" / "vehicle_dcc")
    started = time.monotonic()
    build = _bash(request.param, ws, timeout=600)
    elapsed = time.monotonic() - started
    assert build.returncode == 0, f"{request.param} failed:\n{build.stdout[-4000:]}\n{build.stderr[-4000:]}"
    assert "Summary: 2 packages finished" in build.stdout, build.stdout
    print(f"{request.param}: {elapsed:.0f} s")
    return ws, request.param


def test_colcon_finds_both_packages_and_builds_them(workspace):
    ws, _ = workspace
    listed = subprocess.run(["colcon", "list", "--names-only"], cwd=ws, env=_user_environment(),
                            capture_output=True, text=True, check=True).stdout.split()
    assert sorted(listed) == ["vehicle_dcc", "vehicle_dcc_msgs"]
    assert (ws / "install/vehicle_dcc_msgs/share/ament_index/resource_index/packages/vehicle_dcc_msgs").exists()
    for script in ("plant_sim", "corner_controller", "mpid_controller", "imu_logger", "vehicle-dcc"):
        assert os.access(ws / "install/vehicle_dcc/lib/vehicle_dcc" / script, os.X_OK), script


def test_sourced_install_has_the_cli_on_path_and_config_from_the_share_directory(workspace):
    ws, build = workspace
    probe = _bash("""
source install/setup.bash
command -v vehicle-dcc
vehicle-dcc --version
python -c "import vehicle_dcc, vehicle_dcc_msgs; print(vehicle_dcc.__file__); print(vehicle_dcc_msgs.__file__)"
python -c "from vehicle_dcc_msgs.msg import BodyState, CornerState, PlantState" || exit 3
python -c "from vehicle_dcc.params import default_config_dir; print(default_config_dir())"
""", ws, timeout=120)
    assert probe.returncode == 0, probe.stderr
    where, _version, module, msgs, config_dir = probe.stdout.splitlines()
    assert where == str(ws / "install/vehicle_dcc/bin/vehicle-dcc")
    assert Path(config_dir) == ws / "install/vehicle_dcc/share/vehicle_dcc/config"
    assert Path(msgs).is_relative_to(ws / "install/vehicle_dcc_msgs")
    # the Foxglove layout for the bags is installed beside the parameter files (docs/recording.md)
    assert (Path(config_dir) / "foxglove" / "vehicle_dcc.json").is_file()
    if "--symlink-install" in build:
        # the code runs from the workspace's source tree and the share directory links into it
        assert Path(module).resolve().is_relative_to(ws / "src/vehicle_dcc")
        assert (Path(config_dir) / "vehicle_dcc.yaml").is_symlink()
    else:
        assert Path(module).is_relative_to(ws / "install/vehicle_dcc")
        assert not (Path(config_dir) / "vehicle_dcc.yaml").is_symlink()


def test_plant_and_six_corners_from_the_install_space_finish_a_lockstep_run(workspace):
    ws, _ = workspace
    started = time.monotonic()
    run = _bash(RUN_SCRIPT, ws, timeout=300)
    elapsed = time.monotonic() - started
    logs = "\n".join(f"--- {p.name}\n{p.read_text()[-1500:]}" for p in sorted((ws / "run").glob("*.log")))
    assert run.returncode == 0, f"{run.stdout}\n{run.stderr}\n{logs}"
    statuses = run.stdout.split("\n")
    assert "plant_sim exited 0" in statuses, logs
    # SIGTERM is a normal shutdown for a node: every corner was still up at the end and left cleanly
    assert statuses.count("corner exited 0") == len(CORNERS), f"{run.stdout}\n{logs}"
    summary = json.loads((ws / "run/result.json").read_text())
    assert summary["completed"] is True
    assert summary["timing"] == "lockstep"
    assert summary["steps"] == RUN_STEPS
    assert summary["faults"] == [], summary["faults"]  # every corner answered every step in time
    print(f"lockstep run of {RUN_STEPS} steps with {len(CORNERS)} corners: {elapsed:.0f} s")


def test_without_the_share_directory_a_node_names_the_missing_config(workspace):
    """The negative control: the same install, its share directory not on AMENT_PREFIX_PATH. A plain
    build then has no config anywhere and names where it looked; a --symlink-install build's code is the
    source tree, so it finds config/ beside it, as a checkout does."""
    ws, build = workspace
    hide_share = """
source install/setup.bash
export AMENT_PREFIX_PATH=$(echo $AMENT_PREFIX_PATH | tr ':' '\\n' | grep -v '/install/vehicle_dcc$' | paste -sd:)
"""
    if "--symlink-install" in build:
        run = _bash(hide_share + "python3 -c 'from vehicle_dcc.params import default_config_dir as d; print(d())'\n",
                    ws, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        assert run.stdout.strip() == str(ws / "src" / "vehicle_dcc" / "config"), run.stdout
        return
    run = _bash(hide_share + "install/vehicle_dcc/lib/vehicle_dcc/plant_sim --ros-args -p controller:=hps\n", ws,
                timeout=120)
    assert run.returncode != 0
    lines = [ln for ln in (run.stdout + run.stderr).splitlines() if "cannot find the built-in parameter file" in ln]
    assert len(lines) == 1, run.stdout + run.stderr
    assert "vehicle_dcc.yaml" in lines[0] and str(VENV / "share/vehicle_dcc/config") in lines[0]


def test_readme_shows_the_commands_this_test_runs():
    readme = (ROOT / "docs" / "workspace.md").read_text()
    section = readme[readme.index("## Use it in a ROS 2 workspace"):]
    assert RUN_SCRIPT.strip() in section
    for build in ("cd ~/ws && colcon build", "colcon build --symlink-install"):
        assert build in section
