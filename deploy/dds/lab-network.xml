<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS 0.10 configuration for a lab: the server host, the robot's computer and any simulation
     hosts on one wired network. The same file on every machine: nothing in it names a host's own
     interface. Two environment variables (the same on every machine; defaults after ":-") say where the
     lab is:
       GAITOPT_DDS_NETWORK  the lab network's address with the host part 0, e.g. 192.168.10.0: each host
                            uses whichever of its interfaces is on that network (a name such as "eth0"
                            does not fit every host; Cyclone also takes one, as name="...")
       GAITOPT_SERVER_HOST  the server host's address, the unicast discovery peer of every process
     Discovery is multicast (SPDP only) plus that peer, so agents find the server also through switches
     that drop multicast. See deploy/dds/README.md for peers, multicast, buffers and the sysctl settings
     (deploy/sysctl.d/60-gaitopt.conf) that this file's socket buffers need. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="${GAITOPT_DDS_NETWORK:-192.168.10.0}"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="${GAITOPT_SERVER_HOST:-192.168.10.20}"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- The largest legitimate sample is a 600 s trace at 2 kHz (38.4 MB); Cyclone drops anything
           bigger when it arrives, so it never reaches gaitopt's code. -->
      <MaxSampleSize>48MiB</MaxSampleSize>
      <!-- A trace arrives as a burst of 64 KB fragments: the kernel caps these at net.core.rmem_max and
           wmem_max (deploy/sysctl.d/60-gaitopt.conf raises them; gaitopt-robot --check compares). -->
      <SocketReceiveBufferSize min="4MB"/>
      <SocketSendBufferSize min="2MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
