# Message load of the node graph over a window, per topic and summed per link class.

std_msgs/Header header              # stamp = end of the window
float64 window                      # [s] length of the window
TopicTraffic[] topics               # one entry per topic
float64 bus_messages_per_second     # [1/s] everything on the shared vehicle bus
float64 bus_bytes_per_second        # [B/s] everything on the shared vehicle bus
float64 control_bus_bytes_per_second  # [B/s] control-critical part of the bus traffic
