<?xml version="1.0" encoding="UTF-8"?>
<!--
  The recorder process's Fast DDS profile (loaded by auv_control.nodes.recorder unless
  FASTRTPS_DEFAULT_PROFILES_FILE is set already). A recorder starts before the nodes it
  records. Fast DDS announces a participant 5 times in its first 0.4 s, then every 3 s, and
  a node started later learns of an older participant only at its next announcement: step 0,
  which waits for the recorder to match every publisher, waited up to 3 s for it. Here the
  recorder announces itself every 0.2 s for its first 30 s (150 times), then every 3 s as
  usual (docs/runtime.md, "Start-up").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="auv_control_recorder" is_default_profile="true">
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
