<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tandem's Fast DDS profile for network_profile "localhost" (the default).

  Loopback only: no DDS traffic may leave the machine. The Fast DDS backend embeds this file
  at build time and refuses to create a participant unless the resulting QoS has the built-in
  transports off and only UDPv4 transports whitelisted to 127.0.0.1. For other Fast DDS tools
  on this machine: FASTRTPS_DEFAULT_PROFILES_FILE=deploy/fast/localhost.xml.

  - UDPv4 only, no shared memory transport: SIGKILLed processes would leave /dev/shm files.
  - Unicast discovery to 127.0.0.1 only (no multicast locators): the metatraffic and user
    unicast locators are pinned to 127.0.0.1 so that no default multicast locator is added.
  - maxInitialPeersRange 60: each participant on the host takes the next participant id, and
    discovery probes the well-known unicast ports of ids 0..59 (the default of 4 loses
    participants once more than four processes run).
  - leaseAnnouncement 250 ms (default 3 s): a restarted service is a new participant, and the
    running ones match it only once they and it have exchanged announcements; with the default
    period a restart took 0.3 to 3.3 s to rejoin (tests/fault), with 250 ms about 0.25 s, as on
    Cyclone DDS. The lease itself stays at its default (20 s).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tandem_udp_localhost</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>60</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tandem_localhost" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>tandem_udp_localhost</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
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
