"""What the nodes and the analysis share about a rosbag2 bag folder, without ROS: its
metadata.yaml, the error that names what is wrong with a bag, and the versions a recording
states it was made with (custom data ``frictionga.versions``; summary.json's ``versions``).

The CDR coders both need are :mod:`frictionga_ros.cdr`.
"""
from __future__ import annotations

from importlib import metadata as _dist
from pathlib import Path

import yaml

from .core.params import ParameterError

#: the packages whose versions a recording and a summary state: what their numbers depend on
VERSIONED = ("frictionga_ros", "numpy", "numba", "llvmlite", "mujoco", "rclpy")


class BagError(ParameterError):
    """A path that is not a complete bag of this graph; the message says what is missing."""


def metadata(path: Path) -> dict:
    """The rosbag2_bagfile_information of a bag folder's metadata.yaml."""
    try:
        return yaml.safe_load((Path(path) / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{path}/metadata.yaml is not rosbag2 metadata ({exc})") from None


def custom_data(path: Path) -> dict:
    """The bag's custom_data (rosbag2's {key: string}); {} when it has none."""
    custom = metadata(path).get("custom_data") or {}
    return custom if isinstance(custom, dict) else {}


def versions() -> dict[str, str]:
    """{package: installed version} of :data:`VERSIONED` in this environment ("" if absent;
    rclpy from its PyPI wheel ros-jazzy-rclpy or a ROS install's rclpy)."""
    out = {}
    for name in VERSIONED:
        found = ""
        for dist in ((name, "ros-jazzy-rclpy") if name == "rclpy" else (name,)):
            try:
                found = _dist.version(dist)
                break
            except _dist.PackageNotFoundError:
                continue
        out[name] = found
    return out
