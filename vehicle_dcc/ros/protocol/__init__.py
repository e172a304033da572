"""plain state machines of the node protocols, no rclpy.

Each class here holds one protocol's state and takes plain inputs (step numbers, answers as plain
tuples, times as numbers the caller read from its clock, counts) and returns decisions (what to
re-send, whether a step may advance, which corners are lost, whether to wait for the logger, a
deadline miss). The nodes under :mod:`vehicle_dcc.ros.nodes` do the I/O around them: they read the
clock, spin the executor, publish, and report the faults these objects name. So each protocol is
tested without DDS and with time passed in (test/ros/test_protocol_*.py); docs/node-protocols.md
describes them.
"""
