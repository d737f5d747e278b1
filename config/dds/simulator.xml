<?xml version="1.0" encoding="UTF-8"?>
<!--
  The simulator process's Fast DDS profile (loaded by auv_sim.nodes.simulator unless
  FASTRTPS_DEFAULT_PROFILES_FILE is set already): the participant settings of every node
  (node.xml: announced every 0.2 s for its first 30 s), and the writers' heartbeat. A reliable
  reader acknowledges a writer's samples when the writer's heartbeat asks, every 3 s by
  default, so the end of a run, which waits for its last samples to be acknowledged (a
  recorder's included), waited up to 3 s. Here the writers' heartbeat comes every 0.2 s: that
  wait, and the repair of a lost sample, take at most 0.2 s (docs/runtime.md, "End of a run").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="auv_sim_simulator" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>150</count>
            <period><sec>0</sec><nanosec>200000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="auv_sim_simulator_writers" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
