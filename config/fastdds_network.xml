<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of pendulum_ros for a graph open to a network, on purpose:
      export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/fastdds_network.xml
      export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
  The same as config/fastdds.xml (the shipped default, loopback only) except for the
  transports: Fast DDS's built-in ones (shared memory, and UDPv4 on every interface
  with multicast discovery). Anyone on that network in the same ROS_DOMAIN_ID can
  then read and write every topic of the graph (kicks, tables, commands).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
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
