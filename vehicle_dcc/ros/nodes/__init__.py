"""ROS 2 nodes: thin shells that translate messages and parameters into calls of the core."""
