"""The ROS 2 side, and the only part of vehicle_dcc that imports rclpy: thin shells over the core.

- :mod:`.nodes`: plant_sim, corner_controller, mpid_controller, imu_logger and the recorder and
  traffic meter; they translate messages and parameters, the core computes;
- :mod:`.orchestrate`: :func:`~.orchestrate.run_ros`, which starts, watches and stops one run's graph;
- :mod:`.env`: DDS domain claims and discovery isolation; :mod:`.rt_sched`: SCHED_FIFO and affinity.

Nothing is imported here eagerly: ``vehicle_dcc.ros.env`` must stay cheap for the test set-up.
"""
