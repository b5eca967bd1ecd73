"""Benchmarks that print figures (no timed tests); not part of the installed package.

``python -m benchmarks core|graph|sweep|soak|...`` from the source tree (``frictionga bench
...`` finds them there too). They start node processes with frictionga_ros.launch.launcher, as the
tests do.
"""
