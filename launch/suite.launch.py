"""ros2 launch auv_control suite.launch.py [scenario:=nominal] [controller:=iagsta]
                                          [vehicle:=NAME] [record:=BAG_DIR]
                                          [mode:=lockstep] [rt_priority:=50] [duration:=S]
                                          [namespace:=/NS]
                                          [viewer:=PORT]

The same nodes with the same ROS arguments as `bringup` (it calls bringup's plan(), so
the two cannot drift apart); the launch shuts down when the simulator exits.
Unlike `bringup`, `ros2 launch` does not return the simulator's exit code: it is logged.

Loading this file imports nothing of the package (bringup imports the numba kernels, about
a second): `ros2 launch ... --show-args` stays fast, and bringup is imported when the
launch runs. DEFAULTS repeats bringup's defaults for the shown arguments; a unit test
(test/test_launch_defaults.py) keeps the two equal.
"""
from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

# launch argument -> bringup option; an empty value means "bringup's default"
ARGUMENTS = {
    'scenario': ('--scenario', 'name in config/scenarios or a path to a scenario YAML'),
    'controller': ('--controller', 'iagsta, agsta, gsta or pid'),
    'vehicle': ('--vehicle', "override the scenario's vehicle preset"),
    'record': ('--record', 'record an MCAP bag into this (new) directory'),
    'mode': ('--mode', 'lockstep or realtime'),
    'rt_priority': ('--rt-priority', 'realtime mode: SCHED_FIFO priority of the sensor-to-thrust chain; 0: none'),
    'duration': ('--duration', 'override the scenario duration (s)'),
    'namespace': ('--namespace', 'e.g. /leonard'),
    'viewer': ('--viewer', 'serve the run to Foxglove on this port of localhost (e.g. 8765); empty: no viewer'),
}
# bringup's defaults of the options above that have one (the others default to empty)
DEFAULTS = {'scenario': 'nominal', 'controller': 'iagsta', 'mode': 'lockstep', 'rt_priority': '50'}
# bringup's start order (the simulator waits for the others through its wait_for parameter)
ORDER = ('recorder', 'viewer', 'trajectory', 'disturbance', 'controller', 'allocator', 'simulator')
RECORDER_SIGTERM_TIMEOUT = '20'  # the recorder finishes the bag after SIGINT (bringup waits 20 s)


def node_specs(values: dict[str, str]) -> list[tuple[str, str, list[str]]]:
    """(executable, node name, ROS arguments) per node, from launch-argument values."""
    from auv_sim.cli.bringup import NODES, parser, plan
    argv: list[str] = []
    for key, (option, _help) in ARGUMENTS.items():
        value = str(values.get(key, '') or '')
        if value:
            argv += [option, value]
    ros_args = plan(parser().parse_args(argv)).ros_args
    return [(exe, NODES[exe][1], list(ros_args[exe])) for exe in ORDER if exe in ros_args]


def _setup(context):
    values = {key: LaunchConfiguration(key).perform(context) for key in ARGUMENTS}
    actions = []
    simulator = None
    for exe, name, ros_args in node_specs(values):
        extra = {'sigterm_timeout': RECORDER_SIGTERM_TIMEOUT} if exe == 'recorder' else {}
        node = Node(package='auv_control', executable=exe, name=name, ros_arguments=ros_args,
                    output='screen', **extra)
        if exe == 'simulator':
            simulator = node
        actions.append(node)

    def _simulator_done(event, _context):
        return [LogInfo(msg=f'simulator exited with code {event.returncode}; shutting down'),
                EmitEvent(event=Shutdown(reason='simulator finished'))]

    actions.append(RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=_simulator_done)))
    return actions


def generate_launch_description() -> LaunchDescription:
    declared = [DeclareLaunchArgument(key, default_value=DEFAULTS.get(key, ''), description=help_text)
                for key, (_option, help_text) in ARGUMENTS.items()]
    return LaunchDescription([*declared, OpaqueFunction(function=_setup)])
