"""Analysis of the hexapod: the offline simulator, run records, metrics, figures, tuning,
benchmarks, and the recording (rosbag2/MCAP) and reporting tools of the ROS 2 graph.

* ``simulate``     console script ``simulate``: plant + kinematics + controller in one process
* ``results``      ``RunRecord`` and its metrics (ROS-free); ``figures``: its plots
* ``study``, ``study_run``, ``tuning``: robustness and tuning studies on Dask (ROS-free)
* ``bench``, ``bench_controller``: benchmarks (ROS-free)

* ``typestore``    rosbags typestore: ROS2_JAZZY + hexapod_msgs from the .msg files (ROS-free)
* ``bag_writer``   ``BagWriter``: CDR bytes -> rosbag2 v9 MCAP bag with embedded definitions (ROS-free)
* ``recording``    the recorder's plan (topics, QoS, ready counts), accounting and shutdown (ROS-free)
* ``recorder_node`` console script ``recorder_node``: raw subscriptions -> ``recording.Recording``
* ``report``       console script ``report``: bags -> RunRecord -> metrics.json, figures, report.md
* ``record_bag``   RunRecord -> bag of per-step messages, as the graph publishes them (ROS-free)
"""
