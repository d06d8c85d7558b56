<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile that confines every participant to the shared-memory transport: no UDP, no
  multicast discovery, nothing leaves this machine. The Makefile and the test harness point
  FASTRTPS_DEFAULT_PROFILES_FILE here. To talk to a robot over the network, run the nodes without
  it (unset FASTRTPS_DEFAULT_PROFILES_FILE), see README "DDS confinement".

  port_queue_capacity: how many messages a participant's listening port holds before its
  receiving thread takes them (Fast DDS's default: 512); a message that finds the port full is
  dropped, and a best-effort subscriber (the nodes' joint_states) never sees it. Bag replays
  under two CPU hogs on a 2-core machine lost joint states in 4 of 10 runs of three replay
  tests with 512, in none of 12 with 8192 (about a third of a megabyte of shared memory per
  participant).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_only</transport_id>
      <type>SHM</type>
      <port_queue_capacity>8192</port_queue_capacity>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="shm_only_participant" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>shm_only</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
