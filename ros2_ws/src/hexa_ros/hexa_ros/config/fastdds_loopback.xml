<?xml version="1.0" encoding="UTF-8" ?>
<!-- hexa: keep DDS on this host by construction. Shared memory between processes,
     UDPv4 only on 127.0.0.1 (discovery and fallback data), no built-in transports
     (which would bind every interface). A multi-machine user points
     FASTDDS_DEFAULT_PROFILES_FILE at their own profile. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hexa_shm</transport_id>
        <type>SHM</type>
        <!-- A process that is descheduled for a while (eleven node processes on two cores, a
             realtime graph at 1 kHz) must not lose samples: a port holds 4096 of them, not
             Fast DDS' default 512 (with it the recorder and the evaluator lost up to a third
             of a realtime paper line), and a segment 2 MiB of payloads (eleven processes fit a
             container's 64 MiB /dev/shm). -->
        <segment_size>2097152</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hexa_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hexa_loopback_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>hexa_shm</transport_id>
          <transport_id>hexa_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- A reliable writer repairs a lost sample when a reader answers its heartbeat: every
         100 ms, not Fast DDS' default 3 s, so a repair reaches the recorder and the evaluator
         while they drain at the end of a run (hexa_ros.qos keeps what is resent). -->
    <data_writer profile_name="hexa_writer" is_default_profile="true">
      <times>
        <heartbeat_period><sec>0</sec><nanosec>100000000</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
