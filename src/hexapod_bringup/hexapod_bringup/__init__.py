"""Bring-up of the hexapod node graph.

:mod:`.plan` computes the node set, each node's arguments and its start gates from the
options (ROS-free data); :mod:`.graph` is the runner and its command line
(``ros2 run hexapod_bringup graph``, ``scripts/graph.sh``).
"""
