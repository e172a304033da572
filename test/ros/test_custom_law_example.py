"""examples/custom_law.py, as a user runs it: a corner law defined and registered in the user's own file runs
in process and on the ROS graph (each corner its own process, importing that file), bit-identical.

It changes no file of the package: the example is run from a copy outside the repository, as a user's
file would be.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "custom_law.py"


def test_the_custom_law_example_runs_on_the_graph_bit_identical_to_in_process(tmp_path):
    user_file = tmp_path / "my_law.py"
    shutil.copy(EXAMPLE, user_file)
    out = subprocess.run([sys.executable, str(user_file), "--ros", "--duration", "0.6"], capture_output=True,
                         text=True, timeout=600, cwd=tmp_path, env=dict(os.environ))
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert any(line.startswith("in process, stroke_hold") and "150 steps" in line for line in lines), out.stdout
    graph = [line for line in lines if line.startswith("on the ROS graph, stroke_hold: 150 steps")]
    assert graph and graph[0].endswith("the record is bit-identical to the in-process run"), out.stdout


def test_the_example_refuses_a_bad_duration_by_name(tmp_path):
    out = subprocess.run([sys.executable, str(EXAMPLE), "--duration", "nan"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and "--duration nan" in out.stderr and "Traceback" not in out.stderr
