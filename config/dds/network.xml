<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile that OPENS the ROS graph to the networks of this machine, on purpose
  (docs/install.md, "Network exposure"): Fast DDS's own transports, i.e. UDPv4 on every
  interface plus shared memory, multicast discovery. Any host that can reach this one and
  uses the same ROS_DOMAIN_ID joins the graph and can publish commands to the plant.

      export FASTRTPS_DEFAULT_PROFILES_FILE=$PWD/config/dds/network.xml
      export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
      source ros2_ws/env.sh

  To open one interface only, copy this file and list its address in an
  interfaceWhiteList (see loopback.xml for the layout).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- As in loopback.xml: reliable writers heartbeat every 50 ms, so that a dropped sample
         is repaired at once (lockstep runs wait on their recorder). -->
    <data_writer profile_name="suspension_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
    <participant profile_name="suspension_network" is_default_profile="true">
      <rtps/>
    </participant>
  </profiles>
</dds>
