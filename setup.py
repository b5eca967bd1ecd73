"""frictionga_ros: Liaw & Huang (1998) contact friction compensation as a ROS 2 Jazzy node graph."""
from glob import glob

from setuptools import find_packages, setup

package_name = "frictionga_ros"

NODES = ["plant", "controller", "learner", "recorder", "player", "viewer"]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["frictionga_ros", "frictionga_ros.*"]),
    package_data={package_name: ["msgdefs.json"]},  # the message types' stored definitions
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob("config/*.yaml"))
         + ["config/frictionga_arm.urdf", "config/foxglove_layout.json",
            "config/fastdds_loopback.xml", "config/fastdds_writers.xml"]),
    ],
    python_requires=">=3.10",
    # what the package imports beyond ROS 2 for the graph, the bag, the report and the
    # in-process runs (package.xml names the same under rosdep keys); ROS 2 itself is not a
    # requirement here: a sourced ROS 2 Jazzy install provides it, and the PyPI route installs
    # the ros-jazzy-* wheels with the extra "ros" (pip install .[ros])
    install_requires=[
        "numpy>=1.26",
        "numba>=0.60",
        "llvmlite",  # numba's own; the MuJoCo plant's kernels call C by address with it
        "pyyaml",
        "rosbags>=0.11",
        "mcap>=1.6",  # the release whose public Writer.flush() (the checkpoint) was checked
        "matplotlib>=3.8",
        "tqdm>=4.60",
    ],
    # the optional features (frictionga_ros/core/extras.py guards each import)
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-std-msgs", "ros-jazzy-sensor-msgs",
                "ros-jazzy-geometry-msgs", "ros-jazzy-rosgraph-msgs",
                "ros-jazzy-diagnostic-msgs", "ros-jazzy-common-interfaces"],
        "mujoco": ["mujoco>=3.1"],  # the second plant (engine: mujoco)
        "sweep": ["pyarrow>=14",  # the sweep store (Parquet)
                  "dask[distributed]>=2024.1"],  # sweeps on a cluster (the `dask` command)
        "live": ["foxglove-sdk>=0.30"],  # the viewer's Foxglove WebSocket server
        "all": ["frictionga_ros[mujoco,sweep,live]"],  # every feature
        "test": ["pytest>=8", "pytest-xdist>=3", "hypothesis>=6", "mcap-ros2-support>=0.5",
                 "urdf-parser-py>=0.0.4", "colcon-common-extensions", "setuptools",
                 "websockets>=12"],  # benchmarks/foxglove_client.py: a Foxglove client
    },
    zip_safe=True,
    maintainer="frictionga_ros developers",
    maintainer_email="frictionga-ros@example.org",
    description="Contact friction compensation with an on-line genetic algorithm "
                "(Liaw & Huang 1998) as a ROS 2 Jazzy node graph",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [f"{n} = {package_name}.nodes.{n}:main" for n in NODES]
        + ["frictionga = frictionga_ros.cli:main"],
    },
)
