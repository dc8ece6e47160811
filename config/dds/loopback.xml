<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the project's processes: the ROS graph stays on this machine.

  ros2_ws/env.sh points FASTRTPS_DEFAULT_PROFILES_FILE here (unless you set a profile) and sets
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps takes the transports from this
  file (with LOCALHOST it would add its own UDP transport, bound to every interface).

  - One UDPv4 transport, allowed on 127.0.0.1 only: every socket (discovery, data, and the
    senders) is bound to the loopback address; nothing listens on 0.0.0.0 or a LAN address.
  - No multicast: discovery goes to the well-known unicast ports of participants 0..31 on
    127.0.0.1 (the initial peers), and each participant listens on 127.0.0.1 only.
  - Participants of another host are ignored even if their announcements were to arrive.
  - No shared-memory transport: a peer that dies or is stopped while it holds the lock of a
    shared-memory port blocks every writer to that port for 1 s per attempt (a lock timeout
    compiled into Fast DDS 2.14, no profile setting), and opening a restarted peer's port may
    wait up to a third of healthy_check_timeout_ms; both would stall the 1 kHz controller
    loop inside publish. UDP on the loopback interface has no lock shared with a peer, and its
    lockstep throughput is the same within the measurement's spread (docs/install.md,
    "Network exposure").

  To open the graph to a network on purpose, see docs/install.md ("Network exposure").
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Participants reachable by discovery on this host and domain (well-known ports). -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <!-- A full socket buffer drops the datagram (reliable writers repair it) instead of
             blocking the publishing thread. -->
        <non_blocking_send>true</non_blocking_send>
      </transport_descriptor>
    </transport_descriptors>

    <!-- Reliable writers announce what they hold every 50 ms (Fast DDS's default: 3 s), so a
         sample dropped on the way (a full socket buffer under load) is repaired within about
         50 ms. With 3 s a lockstep run stalled for seconds: its recorder waited on the repair,
         fell idle and closed the bag; the plant, holding for the recorder, then failed. -->
    <data_writer profile_name="suspension_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>

    <participant profile_name="suspension_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>loopback_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <ignoreParticipantFlags>FILTER_DIFFERENT_HOST</ignoreParticipantFlags>
          </discovery_config>
          <avoid_builtin_multicast>true</avoid_builtin_multicast>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
