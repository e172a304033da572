"""The package's layering (docs/architecture.md): imports only run downward, and rclpy stays in ros/.

The import graph is read from the source with ast, function-level (lazy) imports included, so a
deferred import cannot hide an upward edge.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import vehicle_dcc

PACKAGE_DIR = Path(vehicle_dcc.__file__).resolve().parent
KERNEL = ("errors", "params", "signals", "corners", "topics", "kernel_cache", "architectures")
# Who may import whom, between the parts of the package (the arrows of docs/architecture.md).
ALLOWED = {
    "kernel": set(),
    "control": {"kernel"},
    "model": {"kernel", "control"},   # the plant's ideal corner takes control.ideal's emulated impedance
    "bus": {"kernel"},
    "sim": {"kernel", "control", "model"},
    "recording": {"kernel", "model", "sim"},
    "reliability": {"kernel", "model", "sim", "recording"},
    "report": {"kernel", "model", "sim"},
    "study": {"kernel", "control", "model", "sim"},
    "ros": {"kernel", "control", "model", "bus", "sim", "recording", "reliability"},
    "commands": {"kernel", "control", "model", "bus", "sim", "recording", "reliability", "report", "ros", "study"},
    "cli": {"kernel", "commands"},
}
ROS_PACKAGES = ("rclpy", "rosidl_runtime_py", "rosgraph_msgs", "std_msgs", "sensor_msgs", "builtin_interfaces",
                "rcl_interfaces", "vehicle_dcc_msgs")
ROS_ALLOWED = ("ros",)   # rclpy and the message packages are imported under ros/ only, without exceptions
# The command line sits above ros/ and imports its modules, so only the parts below it load without rclpy.
RCLPY_FREE_EXCLUDES = ("ros", "commands")


def _modules() -> dict[str, tuple[Path, bool]]:
    found = {}
    for path in PACKAGE_DIR.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE_DIR).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        found[".".join(parts)] = (path, is_package)
    return found


MODULES = _modules()


def _imports(module: str) -> tuple[set[str], set[str]]:
    """(modules of this package, top-level outside packages) that ``module`` imports anywhere in it."""
    path, is_package = MODULES[module]
    here = module.split(".") if module else []
    if not is_package:
        here = here[:-1]
    inside, outside = set(), set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                name = alias.name
                if name == "vehicle_dcc" or name.startswith("vehicle_dcc."):
                    inside.add(name.removeprefix("vehicle_dcc").lstrip("."))
                else:
                    outside.add(name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - (node.level - 1)]
                target = ".".join([*base, *([node.module] if node.module else [])])
            elif node.module == "vehicle_dcc" or node.module.startswith("vehicle_dcc."):
                target = node.module.removeprefix("vehicle_dcc").lstrip(".")
            else:
                outside.add(node.module.split(".")[0])
                continue
            for alias in node.names:   # "from . import topics" imports the module topics
                candidate = f"{target}.{alias.name}" if target else alias.name
                inside.add(candidate if candidate in MODULES else target)
    inside.discard(module)
    return inside, outside


def _part(module: str) -> str:
    head = module.split(".")[0]
    return "kernel" if module == "" or head in KERNEL else head


GRAPH = {module: _imports(module) for module in MODULES}


def test_every_module_belongs_to_a_known_part():
    assert {_part(m) for m in MODULES} <= set(ALLOWED), sorted({_part(m) for m in MODULES} - set(ALLOWED))


def test_imports_run_only_downward():
    upward = []
    for module, (inside, _) in GRAPH.items():
        if module == "":
            continue  # the facade: its exports are lazy (PEP 562) and checked below
        for target in inside:
            if target == "":
                continue  # "from .. import __version__"
            source_part, target_part = _part(module), _part(target)
            if source_part != target_part and target_part not in ALLOWED[source_part]:
                upward.append(f"{module} -> {target} ({source_part} may not import {target_part})")
    assert not upward, "\n".join(sorted(upward))


def test_no_import_cycle():
    """Tarjan's strongly connected components over the module graph: every component is one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in GRAPH[node][0]:
            if target not in MODULES or target == "":
                continue
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in MODULES:
        if module not in index:
            visit(module)
    assert not cycles, cycles


def test_rclpy_only_in_the_ros_side():
    offenders = sorted(f"{module}: {sorted(set(outside) & set(ROS_PACKAGES))}"
                       for module, (_, outside) in GRAPH.items()
                       if set(outside) & set(ROS_PACKAGES) and _part(module) not in ROS_ALLOWED)
    assert not offenders, offenders


def test_the_core_imports_without_rclpy():
    """Every module outside ros/ and commands/ imports in a fresh interpreter without loading rclpy,
    and so does the facade, including run_inproc."""
    core = sorted(f"vehicle_dcc.{m}" if m else "vehicle_dcc" for m in MODULES if _part(m) not in RCLPY_FREE_EXCLUDES)
    code = ("import importlib, sys\n"
            f"for name in {core!r}: importlib.import_module(name)\n"
            "from vehicle_dcc import run_inproc, load_config, load_scenario\n"
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{ROS_PACKAGES!r})\n"
            "print(','.join(loaded))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"ROS modules loaded by the core: {out.stdout.strip()}"


def test_public_api():
    import vehicle_dcc as api  # noqa: PLC0415

    root = PACKAGE_DIR.parent
    assert f"<version>{api.__version__}</version>" in (root / "ros" / "vehicle_dcc" / "package.xml").read_text()
    assert f'version="{api.__version__}"' in (root / "ros" / "vehicle_dcc" / "setup.py").read_text()
    for name in ("load_config", "load_scenario", "run_inproc", "run_ros"):
        assert callable(getattr(api, name)), name
    from vehicle_dcc.ros.orchestrate import run_ros  # noqa: PLC0415
    from vehicle_dcc.sim.engine import run_inproc  # noqa: PLC0415

    assert api.run_ros is run_ros and api.run_inproc is run_inproc
    with pytest.raises(AttributeError, match="no attribute 'run_everything'"):
        api.run_everything  # noqa: B018


LINE_LIMIT = 500


def test_modules_stay_small_or_say_why():
    """No module over about 500 lines unless its docstring says why (a "Why one module" paragraph)."""
    long = []
    for module, (path, _) in MODULES.items():
        lines = path.read_text().count("\n")
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        if lines > LINE_LIMIT and "Why one module" not in doc:
            long.append(f"{path.relative_to(PACKAGE_DIR)}: {lines} lines")
    assert not long, long
