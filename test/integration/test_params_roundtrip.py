"""Controller parameters: a dump of the live values reloads to the same values. (Real-time pacing:
test_realtime_load.py, whose runs are real-time runs of separate processes.)"""
import subprocess
import sys
import time

import yaml
from harness import ROOT, Listener, ros_env, use_domain
from test_suite import _get, _set


def _dump(node, target):
    """What `ros2 param dump` writes: every parameter of the node in params-file format."""
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(node, target)
    assert client.wait_for_services(timeout_sec=10)
    fut = client.list_parameters()
    while not fut.done():
        time.sleep(0.01)
    names = sorted(n for n in fut.result().result.names if n != 'use_sim_time')
    values = _get(node, target, names)
    return names, {'/**/controller': {'ros__parameters': {
        n: parameter_value_to_python(v) for n, v in zip(names, values, strict=True)}}}


def _start_controller(domain, *extra):
    return subprocess.Popen([sys.executable, '-m', 'auv_control.nodes.controller', '--ros-args',
                             '--params-file', str(ROOT / 'config/params/controller.yaml'), *extra],
                            env=ros_env(domain), cwd=ROOT, stderr=subprocess.PIPE, text=True)


def test_dumped_parameters_reload_to_the_same_values(tmp_path):
    from rclpy.parameter import Parameter
    use_domain(57)
    lis = Listener({}, name='dumper')
    first = _start_controller(57)
    try:
        assert _set(lis.node, '/controller', [Parameter('psi.mu', value=0.013),
                                              Parameter('controller_type', value='agsta')])[0].successful
        names, dump = _dump(lis.node, '/controller')
        path = tmp_path / 'dump.yaml'
        path.write_text(yaml.safe_dump(dump))
        first.terminate()
        first.wait(10)
        second = _start_controller(57, '--params-file', str(path))
        try:
            _, again = _dump(lis.node, '/controller')
        finally:
            second.terminate()
            second.wait(10)
    finally:
        if first.poll() is None:
            first.kill()
        lis.close()
    assert len(names) > 90
    assert again == dump
    assert dump['/**/controller']['ros__parameters']['psi.mu'] == 0.013
