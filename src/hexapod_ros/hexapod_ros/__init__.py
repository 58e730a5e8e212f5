"""ROS wiring shared by every hexapod node. No math lives here.

* :mod:`.topics`: the graph's topic names (docs/DESIGN.md lists them with types/rates).
* :mod:`.qos`: the QoS profiles of per-step and latched topics.
* :mod:`.params`: parameter declaration with descriptors (ranges, read-only).
* :mod:`.diagnostics`: a 1 Hz ``/diagnostics`` reporter of counters and state.
* :mod:`.spin`: the one node ``main()`` skeleton every console script uses.
* :mod:`.sched`: SCHED_FIFO for a node once it is ready (``--sched-fifo N``).
* :mod:`.counts`: the ``"/topic:count"`` match lists, parsed without rclpy.
"""
