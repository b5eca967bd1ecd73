<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS writer settings that every node of this package loads for itself when it starts
     with no Fast DDS profile of the user's (FASTRTPS_DEFAULT_PROFILES_FILE unset): started by
     hand, by `ros2 run` or by a test, a node then behaves as under scripts/run_case.sh, whose
     config/fastdds_loopback.xml has the same writer settings (plus loopback-only UDP).
     Writers send a heartbeat every 100 ms (Fast DDS: 3 s): a publisher that waits until its
     subscribers acknowledged what it sent (the player every half history, every node at the
     end of a run) waits for acknowledgements that answer heartbeats; with 3 s the player took
     67.8 s for a 10 s bag at rate 1.0 and a run's end waited 1.6 s. UDPv4 only, on every
     interface (run_case.sh's profile: the loopback only), no shared memory: a writer's
     heartbeats to a paused reader over shared memory were seen to leave it without the
     sample it missed (a fresh-clone CI run: the plant paused 3 s never got the command sent
     meanwhile), and a killed node leaves nothing in /dev/shm. A participant's lease is 8 s,
     announced every second (Fast DDS: 20 s, 3 s), as in run_case.sh's profile, which says
     why. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>frictionga_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="frictionga_udp" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>frictionga_udp</transport_id>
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
