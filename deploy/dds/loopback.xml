<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS 0.10 configuration for one machine: loopback only, no multicast, unicast discovery to
     127.0.0.1. Used by deploy/demo and every test (each test picks its own domain id). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <!-- Traces of 30 000 samples per channel are fragmented; bigger messages mean fewer fragments. -->
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Off by one in 0.10: N admits N processes per domain; tests run up to a dozen. -->
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- The largest legitimate sample is a 600 s trace at 2 kHz (38.4 MB); Cyclone drops anything
           bigger when it arrives, so it never reaches gaitopt's code. -->
      <MaxSampleSize>48MiB</MaxSampleSize>
      <SocketReceiveBufferSize min="2MB"/>
      <SocketSendBufferSize min="1MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
