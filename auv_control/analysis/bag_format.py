"""What a recorded bag holds besides the contract topics: names the recorder writes and the
bag analysis reads (`auv_control.nodes.recorder`, `auv_control.analysis.bag`), defined once."""

#: latched topic carrying the run's provenance (JSON text), also stored as custom data
PROVENANCE_TOPIC = '/auv_control/provenance'
PROVENANCE_TYPE = 'std_msgs/msg/String'
#: custom-data keys of the bag (rosbag2 metadata.yaml / MCAP metadata)
PROVENANCE_KEY = 'auv_control.provenance'
COUNTS_KEY = 'auv_control.counts'          # messages received and written per topic (JSON)
RUN_STATUS_KEY = 'auv_control.run_status'  # the last simulator/status (JSON text)
#: the metadata's ros_distro: the distro whose rosbag2 recorder the bag's layout and times follow
ROS_DISTRO = 'jazzy'
#: the two MCAP times of a message (docs/recording.md, Times); the recorder's provenance
#: ('recorder' mapping, keys 'log_time' and 'publish_time') says which log time a bag has
LOG_TIME_SIM = 'receive time, sim (the last /clock received)'
LOG_TIME_RECEIVED = 'receive time, system clock (rmw received_timestamp)'
PUBLISH_TIME = 'header stamp (a Clock: its time), else the log time'
#: the simulator's status topic (latched; its last sample goes to RUN_STATUS_KEY)
STATUS_TOPIC = 'simulator/status'

#: docs/interfaces.md (relative names resolve in the node's namespace) plus the ROS topics.
CONTRACT_TOPICS: dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    'sensors/pressure': 'sensor_msgs/msg/FluidPressure',
    'sensors/imu': 'sensor_msgs/msg/Imu',
    'odometry/ground_truth': 'nav_msgs/msg/Odometry',
    'thrusters/state': 'sensor_msgs/msg/JointState',
    'thrusters/command': 'sensor_msgs/msg/JointState',
    'reference': 'trajectory_msgs/msg/MultiDOFJointTrajectory',
    'disturbance/wrench': 'geometry_msgs/msg/WrenchStamped',
    'disturbance/current': 'geometry_msgs/msg/Vector3Stamped',
    'controller/wrench': 'geometry_msgs/msg/WrenchStamped',
    'controller/internals': 'sensor_msgs/msg/JointState',
    'allocator/unmet': 'geometry_msgs/msg/WrenchStamped',
    'simulator/status': 'std_msgs/msg/String',
    'diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    'robot_description': 'std_msgs/msg/String',
    'thrusters/markers': 'visualization_msgs/msg/MarkerArray',
    'reference/path': 'nav_msgs/msg/Path',
    '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
    '/rosout': 'rcl_interfaces/msg/Log',
}
#: Latched topics of the contract: subscribed transient-local to get the last sample.
LATCHED = frozenset({'reference', 'simulator/status', 'robot_description', 'reference/path'})
#: Contract topics whose suite publishers are volatile (the others offer QOS_DATA or are LATCHED).
VOLATILE_TOPICS = frozenset({'/clock', 'diagnostics', '/parameter_events', '/rosout'})
#: The start-up handshake's reports (latched JSON {"node": name, "matched": {topic: matched
#: publishers}, "subscribers": {topic: matched subscriptions}}, republished on change; not
#: recorded); the lockstep simulator starts once every count equals the graph's.
MATCHED_TOPIC = 'handshake/matched'
