# Traffic of one topic over a measurement window.

string topic                  # fully qualified topic name
string link                   # "corner_local", "bus_control" or "bus_monitoring"
uint64 messages               # messages counted in the window
uint64 payload_bytes          # serialized CDR payload bytes counted in the window
float64 messages_per_second   # [1/s]
float64 bytes_per_second      # [B/s]
