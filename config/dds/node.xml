<?xml version="1.0" encoding="UTF-8"?>
<!--
  The Fast DDS profile of the suite's node processes (loaded by auv_control.nodes.common's
  run_node unless FASTRTPS_DEFAULT_PROFILES_FILE is set already; the simulator's,
  simulator.xml, has the same participant settings). Fast DDS announces a participant 5 times
  in its first 0.4 s, then every 3 s, and a participant learns of an older one only from the
  older one's announcements. Nodes started together do not make their participants within
  0.4 s of each other on a loaded machine (the recorder, quickest to import, 1 s before the
  others even on an idle one), and step 0, which waits for every node, waited up to 3 s for
  the next announcement. Here a node announces itself every 0.2 s for its first 30 s
  (150 times), then every 3 s as usual (docs/runtime.md, "Start-up").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="auv_control_node" is_default_profile="true">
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
</profiles>
