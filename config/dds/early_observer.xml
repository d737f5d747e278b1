<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for an observer that joins the graph before the suite starts and that the
  simulator is told to wait for (its `wait_for` parameter): a test's listener, a
  benchmark's probe, your own subscriber. Fast DDS announces a participant 5 times in its
  first 0.4 s, then every 3 s, so a suite started later learns of an older participant only
  at its next periodic announcement, and step 0 waits up to 3 s for it. This profile makes
  the observer announce every 0.2 s. Load it in the observer's process only:
      FASTRTPS_DEFAULT_PROFILES_FILE=config/dds/early_observer.xml ros2 run ...
  (docs/runtime.md, "Start-up").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="auv_control_early_observer" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
