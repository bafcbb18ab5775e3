<?xml version="1.0" encoding="UTF-8"?>
<!--
  Tandem's Cyclone DDS profile for a LAN (network_profile "lan"). Opt-in: unlike the
  localhost profile this one talks to other machines.

  This is a template: the Cyclone backend substitutes the placeholders from the participant
  configuration (config lan_interface / lan_peers) before handing it to Cyclone:
    {{INTERFACE}}        the NetworkInterface element: address="..." for an IP address,
                         name="..." for an interface name, autodetermine="true" when empty
    {{ALLOW_MULTICAST}}  "false" when unicast peers are given, "true" otherwise
    {{PEERS}}            one <Peer address="..."/> per configured peer (may be empty)
  The placeholders use {{ }} rather than ${ } because Cyclone expands ${VAR} from the
  environment itself.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface {{INTERFACE}}/>
      </Interfaces>
      <AllowMulticast>{{ALLOW_MULTICAST}}</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
      <Peers>{{PEERS}}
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
