<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS transport profile for wire-level traffic measurements (vehicle_dcc, docs/bus.md):
  UDPv4 only, no shared-memory transport, so every sample between processes crosses a network
  interface whose kernel byte counters can be read. Selected with
  FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x, used by ROS 2 Jazzy) or FASTDDS_DEFAULT_PROFILES_FILE.
  Only the participant's transports change; QoS stay as the nodes set them, so
  RMW_FASTRTPS_USE_QOS_FROM_XML is not needed.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>vehicle_dcc_udpv4</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="vehicle_dcc_udp_only" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>vehicle_dcc_udpv4</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
