"""Names that the dead-code pass of `./dev test` (vulture) cannot see used, because what uses
them is not Python code of this repository that it reads: a framework calls or reads them by
name or by signature. Each entry says who. vulture parses this file; nothing imports it.
A name listed here counts as used everywhere, so list only such names; dead code is removed."""
from vulture.whitelist_utils import Whitelist

_ = Whitelist()

# numpy: setting an array's flag makes it read-only (arrays shared by frozen records)
_.writeable
# numba: an @intrinsic's first parameter is the typing context that numba passes (vecmath)
_.typingctx
# numba: numba.core.event.Listener's callbacks (jit.CompileReporter, nodes.kernel_load, bench
# startup trace) and a cache locator's stamp, which numba.core.caching calls (jit._PackageStamp)
_.on_start
_.on_end
_.get_source_stamp
# ROS message fields that a publisher sends: visualization_msgs/Marker (nodes.viz),
# sensor_msgs/FluidPressure (nodes.sim_messages)
_.action
_.frame_locked
_.variance
# inspect.signature reads __signature__: rclpy passes MessageInfo to a callback by its
# signature (nodes.recorder, bench startup trace)
_.__signature__
# foxglove-sdk's ServerListener callbacks (nodes.viewer)
_.on_subscribe
_.on_unsubscribe
# sys: the hook that the interpreter calls for an unraisable exception (runtime.stop)
_.unraisablehook
# signal.signal passes (signum, frame) to its handler (cli.bringup)
_.signum
# console scripts that setup.py's entry_points name as strings (runtime.entry)
_.trajectory
_.replay
# dataclass fields read by name: the ROS parameters declared from a node's parameter record
# (config.node_params, auv_sim.node_params), the metric table's columns (analysis.metrics,
# analysis.tables), the bag's series (analysis.run, test_bag_compat) and the Wilson bounds of a
# result record (analysis.statistics.Share)
_.thread_priority
_.rms_above_1hz
_.dominant_hz
_.thrust_state
_.a_hi
_.b_lo
# numba kernel: plant.kernels.dynamics_s takes the whole state x (13 components) as the other
# state kernels do; x_dot does not depend on the position
_.px
_.py
_.pz
# pytest: hooks and a module's marks, found by name (test/conftest.py, test/integration)
_.pytest_configure
_.pytest_sessionstart
_.pytest_collection_modifyitems
_.pytest_collection_finish
_.pytest_runtest_setup
_.pytest_runtest_protocol
_.nextitem
_.pytestmark
# pytest: an autouse fixture runs by its scope, never named by a test (test/integration/conftest.py)
_._module_domains
