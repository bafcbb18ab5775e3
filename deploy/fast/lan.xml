<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tandem's Fast DDS profile template for network_profile "lan" (opt-in).

  A template, not a loadable profile: the Fast DDS backend fills in
    @TANDEM_INSTANCE@       a suffix unique in the process (Fast DDS refuses to load two
                            profiles or transports with the same name)
    @TANDEM_LAN_ADDRESS@    the IPv4 address of config.lan_interface (an address or an
                            interface name), the only interface DDS uses
    @TANDEM_LAN_DISCOVERY@  with config.lan_peers: the peers as unicast initial peers and a
                            unicast-only metatraffic locator on the interface (no multicast);
                            without peers: nothing, i.e. Fast DDS's multicast discovery on
                            that interface
  and refuses the result unless the built-in transports are off and the only transport is
  UDPv4 whitelisted to that address. UDP only: no shared memory.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tandem_udp_lan@TANDEM_INSTANCE@</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>@TANDEM_LAN_ADDRESS@</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>60</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tandem_lan@TANDEM_INSTANCE@">
      <rtps>
        <userTransports>
          <transport_id>tandem_udp_lan@TANDEM_INSTANCE@</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- Announce every 250 ms, not every 3 s: see localhost.xml. -->
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <!--@TANDEM_LAN_DISCOVERY@-->
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
