<?xml version="1.0" encoding="UTF-8" ?>
<!--
  fo_quad's Fast DDS profile: all DDS traffic stays on this machine.
  * the only network transport is UDPv4 bound to the loopback interface (127.0.0.1);
  * shared memory (machine-local by nature) carries data between local processes;
  * discovery is unicast to 127.0.0.1: no multicast locator is created;
  * writers send a heartbeat every 50 ms (Fast DDS's default is 3 s), so a node waiting at
    the end of a run for its last messages to be acknowledged is not kept waiting seconds;
  * a reliable writer holds back repairs of a sample for 20 ms after sending it
    (nackSupressionDuration; Fast DDS's default is 0).  With 0 it arms that timer for every
    sample and every reader in another process, which woke Fast DDS's event thread about
    three times per message sent; the graph spent about a tenth of its CPU a step on it.  A sample
    lost in transport is resent at most 20 ms (plus a heartbeat) later.
  Used by `fo-quad run`, the tests and every node started by hand (unless a profile is named
  already) via FASTRTPS_DEFAULT_PROFILES_FILE, together with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
-->
<dds>
  <profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>fo_quad_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>fo_quad_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <data_writer profile_name="fo_quad_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
        <nackSupressionDuration><sec>0</sec><nanosec>20000000</nanosec></nackSupressionDuration>
      </times>
    </data_writer>
    <participant profile_name="fo_quad_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>fo_quad_loopback_udp</transport_id>
          <transport_id>fo_quad_shm</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
