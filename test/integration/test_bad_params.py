"""Parameters over DDS: every node's numeric parameters have a range, a rejected
set (plain or atomic) comes back with a reason and changes nothing, and an atomic set is
checked on the merged values whatever the order of its names.

Every node shows its schema through `ros2 param describe`.

The real executables run as processes on ROS_DOMAIN_ID 94; this process talks to them
through rclpy's parameter client (the ``ros2 param`` services).
"""
from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest
from harness import ROOT, domain, ros_env, use_domain

DOMAIN = 94
TIMEOUT = 300.0  # s, a safety net: node start-up on a loaded machine (never the outcome)

# rclpy enforces a range on scalars only; arrays are checked value by value by the node's
# schema (auv_control.config.schema.Param.check, in the on-set callback).
ARRAY_CHECKS = {
    ('controller', 'wrench_limit'): 'node_params.ControllerNodeParams: 6 values in [0, 1e4]',
    ('controller', 'axes'): 'params.ControllerParams: distinct axes (read-only)',
    ('simulator', 'damping_scale'): 'node_params.SimulatorParams: 6 values in [0.01, 100]',
    ('simulator', 'wait_for'): 'node names',
    ('thrust_allocator', 'failed_thrusters'): 'node_params.AllocatorNodeParams: indices -1..n-1',
    ('thrust_allocator', 'weights'): 'node_params.AllocatorNodeParams: 6 values in [1e-6, 1e6]',
    ('recorder', 'topics'): 'topic names',
}


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    """controller, simulator, allocator, trajectory, disturbance and recorder processes."""
    tmp = tmp_path_factory.mktemp('bad_params')
    env = ros_env(DOMAIN)
    typo = tmp / 'typo.yaml'  # a misspelt name: rcl ignores it, the node warns
    typo.write_text('/**/controller:\n  ros__parameters:\n    levant_l: 4.0\n    z:\n      mu: 0.01\n')
    cmds = {
        'controller': ['auv_control.nodes.controller', '--params-file', str(typo)],
        'simulator': ['auv_sim.nodes.simulator', '-p', 'mode:=realtime', '-p', 'duration:=0.0'],
        'thrust_allocator': ['auv_control.nodes.allocator'],
        'trajectory_generator': ['auv_control.nodes.trajectory'],
        'disturbance_injector': ['auv_sim.nodes.disturbance'],
        'recorder': ['auv_control.nodes.recorder', '-p', f'output:={tmp / "bag"}'],
    }
    procs = {}
    for name, (module, *extra) in cmds.items():
        args = [a for a in extra]
        cmd = [sys.executable, '-m', module, '--ros-args', *args]
        procs[name] = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=open(tmp / f'{name}.log', 'w'),
                                       stderr=subprocess.STDOUT)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    use_domain(DOMAIN)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain(DOMAIN))
    node = rclpy.create_node('param_prober', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield Prober(node, ex, procs, tmp)
    finally:
        for p in procs.values():
            p.send_signal(2)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


class Prober:
    def __init__(self, node, ex, procs, tmp) -> None:
        self.node, self.ex, self.procs, self.tmp, self._clients = node, ex, procs, tmp, {}

    def client(self, target: str):
        from rclpy.parameter_client import AsyncParameterClient
        if target not in self._clients:
            c = AsyncParameterClient(self.node, target)
            deadline = time.monotonic() + TIMEOUT
            while not c.services_are_ready() and time.monotonic() < deadline:
                assert self.procs[target].poll() is None, f'{target} exited {self.procs[target].returncode}'
                self.ex.spin_once(timeout_sec=0.05)
            assert c.services_are_ready(), f'{target}: parameter services not up within {TIMEOUT} s'
            self._clients[target] = c
        return self._clients[target]

    def call(self, target: str, method: str, *args):
        fut = getattr(self.client(target), method)(*args)
        self.ex.spin_until_future_complete(fut, timeout_sec=TIMEOUT)
        assert fut.done(), f'{target}.{method}: no answer'
        return fut.result()

    def values(self, target: str, names: list[str]) -> dict:
        from rclpy.parameter import parameter_value_to_python
        res = self.call(target, 'get_parameters', names)
        return {n: parameter_value_to_python(v) for n, v in zip(names, res.values, strict=True)}

    def set(self, target: str, params: list, atomic: bool = False):
        if atomic:
            return [self.call(target, 'set_parameters_atomically', params).result]
        return self.call(target, 'set_parameters', params).results


def P(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)


def _print_row(target, params, results):
    text = ', '.join(f'{p.name}={p.value!r}' for p in params)
    for r in results:
        print(f'  {target}: set [{text}] -> {"accepted" if r.successful else "REJECTED: " + r.reason}')


def test_every_numeric_parameter_of_every_node_has_a_range(nodes):
    from rcl_interfaces.msg import ParameterType
    numeric = {ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER}
    arrays = {ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
              ParameterType.PARAMETER_STRING_ARRAY}
    missing, counted = [], 0
    for target in nodes.procs:
        names = nodes.call(target, 'list_parameters', [], 0).result.names
        for d in nodes.call(target, 'describe_parameters', list(names)).descriptors:
            if d.name in ('use_sim_time', 'start_type_description_service') or d.name.startswith('qos_overrides'):
                continue
            if d.type in numeric:
                counted += 1
                if not (d.floating_point_range or d.integer_range):
                    missing.append(f'{target}.{d.name}')
            elif d.type in arrays and (target, d.name) not in ARRAY_CHECKS:
                missing.append(f'{target}.{d.name} (array without a documented check)')
    print(f'\n{counted} numeric parameters over {len(nodes.procs)} nodes, all with a range')
    assert not missing, f'numeric parameters without a range: {missing}'


CONTROLLER_REJECTED = [
    ([P('z.k_min', 60.0)], 'exceeds k_max'),
    ([P('z.k1_init', 0.1)], 'outside'),
    ([P('z.mu', -0.5)], 'out of range'),
    ([P('z.mu', math.nan)], 'out of range'),
    ([P('z.eps', math.inf)], 'out of range'),
    ([P('z.beta', 0.0)], 'out of range'),
    ([P('wrench_limit', [1.0, 1.0, math.nan, 1.0, 1.0, 1.0])], 'finite'),
    ([P('wrench_limit', [1.0] * 5)], '6 entries'),
    ([P('controller_type', 'lqr')], 'controller_type'),
    ([P('observer_bandwidth', 3.0)], 'read-only'),
    ([P('z.k_min', 1)], 'type'),  # an integer for a double
]
WATCHED = ['z.k_min', 'z.k_max', 'z.k1_init', 'z.mu', 'z.eps', 'z.beta', 'wrench_limit', 'controller_type',
           'observer_bandwidth', 'psi.mu']


def test_controller_rejects_bad_sets_with_a_reason_and_changes_nothing(nodes, capsys):
    before = nodes.values('controller', WATCHED)
    rows = []
    for params, reason in CONTROLLER_REJECTED:
        res = nodes.set('controller', params)
        rows.append((params, res))
        assert not res[0].successful and reason in res[0].reason, (params, res[0].reason)
        assert nodes.values('controller', WATCHED) == before
    # atomic: one bad name rejects the whole set, in either order
    for params in ([P('psi.mu', 0.05), P('z.mu', -1.0)], [P('z.mu', -1.0), P('psi.mu', 0.05)],
                   [P('z.k_max', 100.0), P('z.k_min', 60.0), P('z.k1_init', 10.0)]):
        res = nodes.set('controller', params, atomic=True)
        rows.append((params, res))
        assert not res[0].successful and res[0].reason
        assert nodes.values('controller', WATCHED) == before
    with capsys.disabled():
        print()
        for params, res in rows:
            _print_row('controller', params, res)


@pytest.mark.parametrize('order', [0, 1], ids=['k_max first', 'k_min first'])
def test_controller_atomic_set_is_checked_on_the_merged_values_in_any_order(nodes, order):
    """k_min above the old k_max together with a larger k_max: fine atomically, either order."""
    params = [P('z.k_max', 100.0 + order), P('z.k_min', 60.0), P('z.k1_init', 70.0)]
    if order:
        params.reverse()
    res = nodes.set('controller', params, atomic=True)
    assert res[0].successful, res[0].reason
    assert nodes.values('controller', ['z.k_min', 'z.k_max', 'z.k1_init']) == {
        'z.k_min': 60.0, 'z.k_max': 100.0 + order, 'z.k1_init': 70.0}
    # one at a time the same values fail: the first (k_min 0.2 -> 60 with k_max 50) is refused
    back = nodes.set('controller', [P('z.k_min', 0.2), P('z.k1_init', 1.0), P('z.k_max', 50.0)], atomic=True)
    assert back[0].successful, back[0].reason


def test_simulator_and_allocator_reject_bad_sets_and_change_nothing(nodes, capsys):
    cases = [
        ('simulator', [P('damping_scale', [1.0, 1.0, math.nan, 1.0, 1.0, 1.0])], False, 'damping_scale'),
        ('simulator', [P('damping_scale', [1.0, 1.0, 0.0, 1.0, 1.0, 1.0])], False, 'damping_scale'),
        ('simulator', [P('damping_scale', [1.0] * 3)], False, 'damping_scale'),
        ('simulator', [P('buoyancy_offset', math.inf)], False, 'out of range'),
        ('simulator', [P('added_mass_scale', 1e4)], False, 'out of range'),
        ('simulator', [P('buoyancy_offset', 5.0), P('damping_scale', [-1.0] * 6)], True, 'damping_scale'),
        ('simulator', [P('watchdog_timeout', 5.0)], False, 'read-only'),
        ('simulator', [P('noise.pressure', 0.0)], False, 'read-only'),
        ('thrust_allocator', [P('weights', [1.0, 1.0, 0.0, 1.0, 1.0, 1.0])], False, 'weights'),
        ('thrust_allocator', [P('weights', [1.0, math.nan, 1.0, 1.0, 1.0, 1.0])], False, 'weights'),
        ('thrust_allocator', [P('failed_thrusters', [17])], False, 'outside'),
        ('thrust_allocator', [P('failed_thrusters', [1]), P('weights', [0.0] * 6)], True, 'weights'),
        ('thrust_allocator', [P('weights', [0.0] * 6), P('failed_thrusters', [1])], True, 'weights'),
    ]
    watched = {'simulator': ['damping_scale', 'buoyancy_offset', 'added_mass_scale', 'watchdog_timeout',
                             'noise.pressure'],
               'thrust_allocator': ['weights', 'failed_thrusters']}
    before = {t: nodes.values(t, n) for t, n in watched.items()}
    rows = []
    for target, params, atomic, reason in cases:
        res = nodes.set(target, params, atomic=atomic)
        rows.append((target, params, res))
        assert not res[0].successful and reason in res[0].reason, (target, params, res[0].reason)
        assert nodes.values(target, watched[target]) == before[target]
    ok = nodes.set('simulator', [P('buoyancy_offset', 2.0), P('damping_scale', [2.0] * 6)], atomic=True)
    assert ok[0].successful, ok[0].reason
    ok = nodes.set('thrust_allocator', [P('failed_thrusters', [-1]), P('weights', [2.0] * 6)], atomic=True)
    assert ok[0].successful, ok[0].reason
    with capsys.disabled():
        print()
        for target, params, res in rows:
            _print_row(target, params, res)


ROS_OWN = ('use_sim_time', 'start_type_description_service')


def test_ros2_param_describe_shows_each_nodes_schema(nodes):
    """What `ros2 param describe` shows (the describe_parameters service) for every node:
    exactly the names of its schema, each with the schema's description (and units),
    read-only flag, range and constraints."""
    from auv_control.model.vehicle import load_vehicle
    from auv_control.nodes.params_bridge import descriptor
    from auv_sim.node_params import node_params
    n = load_vehicle('leonard').thrusters.n
    shown = {}
    for target in nodes.procs:
        names = [x for x in nodes.call(target, 'list_parameters', [], 0).result.names
                 if x not in ROS_OWN and not x.startswith('qos_overrides')]
        expected = node_params(target, n_thrusters=n)
        assert sorted(names) == sorted(expected), target
        for d in nodes.call(target, 'describe_parameters', names).descriptors:
            want = descriptor(expected[d.name])
            assert d.description and d.description == want.description, (target, d.name)
            assert d.read_only == want.read_only, (target, d.name)
            assert list(d.floating_point_range) == list(want.floating_point_range), (target, d.name)
            assert list(d.integer_range) == list(want.integer_range), (target, d.name)
            assert d.additional_constraints == want.additional_constraints, (target, d.name)
            shown[target, d.name] = d
    # a few by hand, independent of the bridge
    mu = shown['controller', 'z.mu']
    assert 'mu' in mu.description and 'P eq. 13' in mu.description and not mu.read_only
    assert (mu.floating_point_range[0].from_value, mu.floating_point_range[0].to_value) == (0.0, 10.0)
    noise = shown['simulator', 'noise.pressure']
    assert noise.description.endswith('[Pa]') and noise.read_only
    assert shown['simulator', 'fail_thruster'].integer_range[0].to_value == n - 1
    assert shown['thrust_allocator', 'failed_thrusters'].integer_range[0].to_value == n - 1
    assert 'one of: lockstep, realtime' in shown['simulator', 'mode'].additional_constraints
    assert 'exactly 6 values' in shown['simulator', 'damping_scale'].additional_constraints
    print(f'\n{len(shown)} parameters over {len(nodes.procs)} nodes described as in their schemas')


def test_a_set_is_validated_in_on_set_and_committed_only_in_post_set():
    """NodeParams commits in the post-set callback: when another on-set callback of the node
    refuses the set, the schema value and the commit hook see nothing of it."""
    import rclpy
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.parameter import Parameter

    from auv_control.nodes.params_bridge import NodeParams
    from auv_sim.node_params import SimulatorParams
    use_domain(DOMAIN)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain(DOMAIN))
    node = rclpy.create_node('post_set_probe', context=ctx)
    try:
        commits, prepared = [], []
        veto = {'on': False}  # declaring runs the on-set callbacks too
        # rclpy calls the newest on-set callback first: this one runs after NodeParams' accepted
        node.add_on_set_parameters_callback(
            lambda ps: SetParametersResult(successful=not veto['on'], reason='vetoed by another callback'))
        params = NodeParams(node, SimulatorParams(), prepare=lambda p: prepared.append(p) or len(prepared),
                            commit=lambda old, new, token, names: commits.append((old, new, token, names)))
        veto['on'] = True
        res = node.set_parameters_atomically([Parameter('buoyancy_offset', value=5.0)])
        assert not res.successful and res.reason == 'vetoed by another callback'
        assert len(prepared) == 1 and prepared[0].buoyancy_offset == 5.0  # validated (built) in on-set
        assert params.value.buoyancy_offset == 0.0 and commits == []       # not committed
        veto['on'] = False
        res = node.set_parameters_atomically([Parameter('buoyancy_offset', value=6.0),
                                              Parameter('damping_scale', value=[2.0] * 6)])
        assert res.successful, res.reason
        (old, new, token, names), = commits
        assert (old.buoyancy_offset, new.buoyancy_offset, new.damping_scale) == (0.0, 6.0, (2.0,) * 6)
        assert token == 2 and sorted(names) == ['buoyancy_offset', 'damping_scale']
        assert params.value == new
        res = node.set_parameters([Parameter('damping_scale', value=[0.0] * 6)])[0]
        assert not res.successful and 'damping_scale[0]=0.0 is outside its range' in res.reason
        assert params.value == new and len(commits) == 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_a_name_a_node_does_not_declare_in_its_params_file_is_warned_about(nodes):
    # an answer means the node spins, and it warns before it spins
    assert nodes.values('controller', ['levant_L', 'z.mu']) == {'levant_L': 5.0, 'z.mu': 0.01}
    log = (nodes.tmp / 'controller.log').read_text()
    assert 'typo.yaml: levant_l not parameters of controller' in log, log
