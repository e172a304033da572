"""vehicle_dcc: decentralized compliance control of multi-axle heavy-truck suspension on ROS 2.

The pure core (params, corners, road, plant, control, engine, metrics) imports no rclpy; the
``nodes`` package and ``orchestrate`` are the thin ROS 2 shells around it.
"""
__version__ = "0.1.0"
