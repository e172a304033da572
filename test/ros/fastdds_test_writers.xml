<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the tests' own writer processes (test/ros/proc_wait.py, fast_ack_environment), never of a
  vehicle_dcc node: config/fastdds_profile.xml plus a 50 ms heartbeat period (Fast DDS's default: 3 s).

  Why: those writers confirm that the reader has matched them by waiting until their first sample is
  acknowledged (wait_for_all_acked). A reliable reader acknowledges when the writer's heartbeat asks, and
  after a single small sample the next heartbeat is the periodic one: measured here (a ChamberPressures
  writer and a reader in two processes, four runs each), the first acknowledgement took 3.0 s in three of
  four runs with the project profile, and 0.006-0.056 s with this one. What it changes: heartbeats, so
  acknowledgements and repairs, come every 50 ms; nothing is waited for any less.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="vehicle_dcc_participant" is_default_profile="true">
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
  <data_writer profile_name="vehicle_dcc_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
