<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tandem's default Cyclone DDS profile: loopback only. Nothing is sent to or accepted from
  another machine: discovery is unicast to 127.0.0.1 (the participant ports of indices 0..50),
  multicast is off, and shared memory (iceoryx) is off because it needs a running iox-roudi.

  The Cyclone backend embeds this file at build time and uses it whenever a participant is
  created with network_profile "localhost" and no profile_file. Plain Cyclone tools can use it
  too:  CYCLONEDDS_URI=file://$PWD/deploy/cyclone/localhost.xml ddsperf ...
  Domain id "any": the domain id comes from the process (TANDEM_DOMAIN_ID), not from here.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Without multicast, peers find each other by probing the ports of participant
           indices 0..MaxAutoParticipantIndex on 127.0.0.1: one index per process. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <SharedMemory>
      <Enable>false</Enable>
    </SharedMemory>
    <Internal>
      <SocketReceiveBufferSize min="default"/>
    </Internal>
  </Domain>
</CycloneDDS>
