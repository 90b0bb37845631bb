<?xml version="1.0" encoding="UTF-8"?>
<!-- Example Cyclone DDS 0.10 configuration for a lab: the server host and the robot's computer on one
     wired network. Replace the interface and peer addresses with your own; keep the same file on every
     machine of the study. Unicast discovery avoids depending on multicast through lab switches. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <!-- The interface on the lab network, by address or name (e.g. eth0). -->
        <NetworkInterface address="192.168.10.20"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="192.168.10.20"/>  <!-- server host -->
        <Peer address="192.168.10.31"/>  <!-- robot computer -->
      </Peers>
    </Discovery>
    <Internal>
      <!-- The largest legitimate sample is a 600 s trace at 2 kHz (38.4 MB); Cyclone drops anything
           bigger when it arrives, so it never reaches gaitopt's code. -->
      <MaxSampleSize>48MiB</MaxSampleSize>
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="2MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
