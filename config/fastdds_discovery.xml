<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of every vehicle_dcc run (vehicle_dcc.ros.env, docs/graph.md):
  each participant re-announces itself every 0.5 s instead of Fast DDS's default 3 s.

  Why: the plant starts last, into a graph of corners that have finished their own initial
  announcements. About half the time it then did not see some of them (or the orchestrator) until
  their next periodic announcement: a graph wait at start of 0 s or about 2.7 s (issue 12). With
  0.5 s it was 0.0 s in 8 of 8 runs on the loaded 2-core machine. The cost is a small announcement
  (one per initial peer port) per participant per 0.5 s.

  Selected through FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x, ROS 2 Jazzy) only when the user has
  not set that variable: a profile of your own wins, and then this one is not read.
  Only discovery timing changes; transports and QoS stay as the rmw and the nodes set them.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="vehicle_dcc_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
