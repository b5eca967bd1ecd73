"""Starting the graph's nodes as processes, ROS 2 launch's part without launch: procs (a
domain of its own, the start order, the logs, cleanup), launcher (``frictionga run`` and
``scripts/run_case.sh``: a whole run and its report) and play (``frictionga play``: a bag
played into the graph's topics). None of them imports a node module."""
