<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS for a run on one machine: UDP on the loopback interface only, no shared memory
     (so that no other interface is bound and a killed node leaves nothing in /dev/shm).
     scripts/run_case.sh exports FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is
     set already. Writers send a heartbeat every 100 ms (Fast DDS: 3 s): the nodes wait at
     the end of a run until their subscribers acknowledged everything, and the acknowledgements
     answer heartbeats; with 3 s a run's end waited 1.6 s for them (measured; lost messages
     are repaired sooner, too). A participant not heard from for 8 s is gone (its lease;
     Fast DDS: 20 s), announced every second: a node that died stays matched that long, and
     its peers' end-of-run flush waits for its acknowledgements until then (with 20 s, its
     whole 10 s); a node paused or stopped for clearly less (the fault tests stop one for 3 s
     and 4 s) keeps its matches, one silent for longer is dropped as dead (docs/faults.md). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>frictionga_loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="frictionga_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>frictionga_loopback_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>8</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="frictionga_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
