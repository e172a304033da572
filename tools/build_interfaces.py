"""Build the rosidl interface package in msg_defs/ into the virtual environment's prefix.

The ROS 2 Jazzy wheels install like a ROS install space into the venv prefix, but about twenty
of their CMake export files name the wheel build machine's interpreter
(/opt/python/cp311-cp311/...). This script points those paths at the running interpreter, then
configures, builds and installs msg_defs/ with plain cmake. It rebuilds only when a file in
msg_defs/ changed (a content hash is kept in the build folder), so `make` stays idempotent.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

WHEEL_BUILD_PREFIX = "/opt/python/cp311-cp311"


def _source_hash(source: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(p for p in source.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(source)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _patch_wheel_cmake_paths(prefix: Path) -> int:
    """Replace the wheel build machine's interpreter paths in CMake files under prefix/share."""
    paths = sysconfig.get_paths()
    numpy_include = None
    try:
        import numpy  # noqa: PLC0415 - only needed here

        numpy_include = numpy.get_include()
    except ImportError:
        pass
    replacements = [
        (f"{WHEEL_BUILD_PREFIX}/lib/python3.11/site-packages/numpy/_core/include",
         numpy_include or f"{paths['purelib']}/numpy/_core/include"),
        (f"{WHEEL_BUILD_PREFIX}/include/python3.11", paths["include"]),
        (f"{WHEEL_BUILD_PREFIX}/lib/python3.11/site-packages", paths["purelib"]),
    ]
    patched = 0
    for cmake_file in (prefix / "share").rglob("*.cmake"):
        text = cmake_file.read_text(errors="surrogateescape")
        if WHEEL_BUILD_PREFIX not in text:
            continue
        for old, new in replacements:
            text = text.replace(old, new)
        cmake_file.write_text(text, errors="surrogateescape")
        patched += 1
    return patched


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=Path(__file__).resolve().parents[1] / "msg_defs")
    parser.add_argument("--build-dir", type=Path, default=Path("build/msg_defs"))
    parser.add_argument("--force", action="store_true", help="rebuild even if msg_defs/ is unchanged")
    args = parser.parse_args(argv)

    prefix = Path(sys.prefix)
    build_dir = args.build_dir.resolve()
    stamp = build_dir / ".source-hash"
    wanted = _source_hash(args.source)
    installed_marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "vehicle_dcc_msgs"
    if not args.force and stamp.exists() and stamp.read_text() == wanted and installed_marker.exists():
        print("vehicle_dcc_msgs is up to date")
        return 0

    patched = _patch_wheel_cmake_paths(prefix)
    if patched:
        print(f"pointed {patched} wheel CMake files at {sys.executable}")
    build_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, CMAKE_PREFIX_PATH=str(prefix), AMENT_PREFIX_PATH=str(prefix))
    env["PATH"] = f"{prefix / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    configure = [
        "cmake", "-S", str(args.source), "-B", str(build_dir),
        f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DCMAKE_PREFIX_PATH={prefix}",
        f"-DPython3_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF",
        "-DCMAKE_BUILD_TYPE=Release",
    ]
    try:
        subprocess.run(configure, check=True, env=env, stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--build", str(build_dir), "--parallel", "2"], check=True, env=env,
                       stdout=subprocess.DEVNULL)
        subprocess.run(["cmake", "--install", str(build_dir)], check=True, env=env, stdout=subprocess.DEVNULL)
    except subprocess.CalledProcessError as err:
        print(f"building msg_defs/ failed: {' '.join(err.cmd[:2])} exited {err.returncode}", file=sys.stderr)
        return 1
    stamp.write_text(wanted)
    print(f"built and installed vehicle_dcc_msgs into {prefix}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
