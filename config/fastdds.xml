<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of pendulum_ros (loaded through FASTRTPS_DEFAULT_PROFILES_FILE,
  which every pendulum_ros process sets to this file unless the caller set it).

  One change from Fast DDS's defaults: a reliable writer sends its periodic heartbeat
  every 0.1 s instead of every 3 s. Readers acknowledge, and ask for what they missed,
  only in answer to a heartbeat, so with the default

  * a sample lost on the way (a full socket buffer on a loaded 2-core machine) is
    resent up to 3 s later: a lockstep plant waiting for that answer stalls, and a
    writer stopped in the meantime takes the sample with it (a recorder misses it);
  * a plant flushing its last ticks before it exits waits up to 3 s for the acks.

  With 0.1 s both take at most about 0.1 s. Only the periodic heartbeat changes; the
  ROS QoS of every topic (reliability, durability, depth) still comes from the code.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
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
