<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of pendulum_ros (loaded through FASTRTPS_DEFAULT_PROFILES_FILE,
  which every pendulum_ros process sets to this file unless the caller set it).
  docs/graph.md, "The Fast DDS profile", says why each setting is here and what it
  measured; the ROS QoS of every topic (reliability, durability, depth) still comes
  from the code.

  * Transports: shared memory and UDPv4 on 127.0.0.1 only, nothing else (no socket on
    another interface, no multicast on the host's network), whatever the environment
    says. To open the graph to a network on purpose, point
    FASTRTPS_DEFAULT_PROFILES_FILE at config/fastdds_network.xml (the same profile
    with Fast DDS's built-in transports) and set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET.
  * Participant lease 2 s (announced every 0.4 s) instead of 20 s: a reader whose
    process died without a goodbye (SIGKILL) stays matched, unacknowledging, until
    its lease runs out, and meanwhile every reliable writer it read from pays for its
    growing backlog on every sample (a killed recorder made the realtime plant's ticks
    up to seconds late). With 2 s that lasts at most 2 s, at a few times the normal cost.
  * Reliable writers heartbeat every 0.1 s instead of 3 s: readers acknowledge, and ask
    for what they missed, only in answer to a heartbeat, so a lost sample is repaired
    and a stopping writer's last samples are acknowledged within about 0.1 s.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>pendulum_ros_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>pendulum_ros_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="pendulum_ros_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
              <nanosec>0</nanosec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>400000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>pendulum_ros_shm</transport_id>
          <transport_id>pendulum_ros_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="pendulum_ros_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
