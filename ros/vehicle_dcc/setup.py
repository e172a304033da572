"""ament_python build of vehicle_dcc: the package, its ament index marker, package.xml and config (with the Foxglove layout).

The code and config/ are the repository root's, reached through the symlinks here (README, "Use it in
a ROS 2 workspace"). colcon runs `setup.py install`/`develop`, which honour setup.cfg's install_scripts
(lib/vehicle_dcc, for `ros2 run`), so bin/vehicle-dcc also puts the CLI on PATH; pip builds a wheel
whose console scripts are already on bin/, so the wrapper stays out of it.
"""
import sys
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "vehicle_dcc"
WRAPPERS = [] if {"bdist_wheel", "editable_wheel"} & set(sys.argv) else [("bin", ["bin/vehicle-dcc"])]

setup(
    name=PACKAGE,
    version="0.2.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/can", glob("config/can/*.dbc")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
        *WRAPPERS,
    ],
    package_data={PACKAGE: ["py.typed"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="vehicle_dcc maintainers",
    maintainer_email="maintainers@vehicle-dcc.org",
    description="Decentralized compliance control of multi-axle heavy-truck suspension on ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "vehicle-dcc = vehicle_dcc.cli:main",
            "plant_sim = vehicle_dcc.ros.nodes.plant_sim:main",
            "corner_controller = vehicle_dcc.ros.nodes.corner_controller:main",
            "imu_logger = vehicle_dcc.ros.nodes.imu_logger:main",
            "mpid_controller = vehicle_dcc.ros.nodes.mpid_controller:main",
        ],
    },
)
