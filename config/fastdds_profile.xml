<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of every vehicle_dcc run (vehicle_dcc.ros.env.fastdds_profile, docs/graph.md).
  Selected through FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x, ROS 2 Jazzy) only when the user has
  not set that variable: a profile of your own wins, and then this one is not read.
  Only discovery timing and one reliable-writer timer change; transports and QoS stay as the rmw and
  the nodes set them.

  1. Participants re-announce every 0.5 s instead of Fast DDS's default 3 s.
     Why: the plant starts last, into a graph of corners that have finished their own initial
     announcements. About half the time it then did not see some of them (or the orchestrator) until
     their next periodic announcement: a graph wait at start of 0 s or about 2.7 s (issue 12). With
     0.5 s it was 0.0 s in 8 of 8 runs on the loaded 2-core machine. The cost is a small announcement
     (one per initial peer port) per participant per 0.5 s.

  2. Every writer's NACK suppression lasts 50 ms instead of 0 (nackSupressionDuration, writer times).
     Why: a reliable writer starts a per-reader NACK-suppression timer with every sample it sends to a
     reliable reader; at 0 s it fires at once, so Fast DDS's event thread woke for almost every sample
     (to move it from UNDERWAY to UNACKNOWLEDGED) and the publishing thread paid the wake-up and the lock
     hand-over. A recorded run sends 27 samples a step to the logger's reliable readers: measured in a
     recorded 30 s DCC run (/proc/<pid>/task, load 5-11), the plant's event thread switched 39 times a step
     (0.19 ms of CPU) and its Python thread 47 times; with 50 ms, 3.5 and 12. A running timer is not
     restarted, so it now fires once per 50 ms per reader.
     What it changes: a NACK for a sample sent less than 50 ms before is not answered; the reader asks
     again at the writer's next heartbeat. No sample is lost: the logger's reader holds back later
     samples until the missing one is repaired, so its flow-control report stops and the plant waits
     (docs/recording.md). Heartbeats come every 3 s (Fast DDS's default), so a repair could already take
     that long; the shared-memory transport between our processes loses nothing in practice.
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
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
