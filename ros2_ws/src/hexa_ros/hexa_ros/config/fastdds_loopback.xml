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
  </profiles>
</dds>
