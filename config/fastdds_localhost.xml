<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast-DDS profile of the hexapod graph on one machine (scripts/env.sh applies it with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT when the user has chosen no discovery range).

  Why: with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, Fast-DDS 2.14 keeps its shared-memory
  transport, whose first send to a new participant's port can run a health check that
  sleeps 1000/3 ms while holding the participant's send lock: every publish() of that
  process then blocks ~333 ms (gdb trace: SharedMemGlobal::open_port_internal ->
  nanosleep under StatefulWriter::matched_reader_add; eProsima/Fast-DDS#6535). Any
  participant joining the domain (a `ros2 topic echo`) could stall the 500 Hz loop.
  Measured in the realtime graph with 4 mid-run joins per 45 s run: default 7 blocks of
  ~330 ms in 5 runs, this profile 0 in 5 (no publish over 5 ms); a pub->sub hop p50 0.132
  -> 0.144 ms, p99 0.167 -> 0.206 ms.

  What: UDPv4 on the loopback interface only, no shared memory, no multicast; discovery
  by unicast to the initial peer 127.0.0.1 (the participant ports of the first 32
  participants of the domain on this host: maxInitialPeersRange, default 4, would leave
  participants 5 and later unable to find each other), which keeps the graph on this
  machine as LOCALHOST did. Socket buffers of 4 MiB (the kernel caps them at
  net.core.rmem_max / wmem_max): the OS default of 208 KiB let a busy reader's socket
  overflow (the kernel's UDP RcvbufErrors counter rising by thousands per run and a bag
  missing LegStates). Writers send a heartbeat every 100 ms (Fast-DDS's default: 3 s): a
  reliable volatile writer drops the samples its readers acknowledged, which they do on a
  heartbeat, so with 3 s a writer at 500 Hz freed up to 1000 samples at once, holding its
  publish() ~4 ms every 3 s (the controller's watchdog tripped on the plant's LegState);
  with 100 ms at most 50 (publish max 1.3 ms in 12 s, was 4.1 ms), and a sample lost
  on a link is repaired within 100 ms instead of 3 s. Two machines (graph.sh role target and host): set
  ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET yourself; then this file is not applied.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hexapod_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hexapod_localhost_udp" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>hexapod_udpv4_loopback</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
    <data_writer profile_name="hexapod_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
