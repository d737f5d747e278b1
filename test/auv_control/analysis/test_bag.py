"""auv_control.analysis.bag / report / cli.analyze on tiny synthetic bags (no ROS).

Bags are written with rosbags' Writer (MCAP storage) and rosbags' typestore serialisation,
with the topic layout of docs/interfaces.md. The metrics are compared with values computed
by hand for constant errors and simple control inputs.
"""

import csv
import json
import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis import report
from auv_control.analysis import tables as paper
from auv_control.analysis.bag import Window, read_run, sample_reference
from auv_control.cli import analyze
from auv_control.errors import BagError
from auv_control.model.kinematics import quat_from_euler

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = 1_000_000_000
DT_NS = 100_000_000  # 10 Hz control samples
N = 51  # stamps 0 .. 5 s
LIMITS = [{'name': 't1', 'min': -25.0, 'max': 30.0}, {'name': 't2', 'min': -25.0, 'max': 30.0}]


# --------------------------------------------------------------------------- message builders


def _time(ns):
    return T['builtin_interfaces/msg/Time'](sec=ns // NS, nanosec=ns % NS)


def _header(ns, frame='odom_ned'):
    return T['std_msgs/msg/Header'](stamp=_time(ns), frame_id=frame)


def _v3(x=0.0, y=0.0, z=0.0):
    return T['geometry_msgs/msg/Vector3'](x=float(x), y=float(y), z=float(z))


def _quat(phi, theta, psi):
    w, x, y, z = quat_from_euler(phi, theta, psi)
    return T['geometry_msgs/msg/Quaternion'](x=x, y=y, z=z, w=w)


def _twist(lin=(0, 0, 0), ang=(0, 0, 0)):
    return T['geometry_msgs/msg/Twist'](linear=_v3(*lin), angular=_v3(*ang))


def odometry(ns, eta):
    pose = T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=eta[0], y=eta[1], z=eta[2]),
                                       orientation=_quat(*eta[3:]))
    return T['nav_msgs/msg/Odometry'](
        header=_header(ns), child_frame_id='base_link_fsd',
        pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
        twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=_twist(), covariance=np.zeros(36)))


def wrench(ns, tau):
    return T['geometry_msgs/msg/WrenchStamped'](
        header=_header(ns, 'base_link_fsd'),
        wrench=T['geometry_msgs/msg/Wrench'](force=_v3(*tau[:3]), torque=_v3(*tau[3:])))


def joint_state(ns, names, *, position=(), effort=()):
    return T['sensor_msgs/msg/JointState'](
        header=_header(ns, 'base_link_fsd'), name=list(names), position=np.array(position, dtype=float),
        velocity=np.zeros(0), effort=np.array(effort, dtype=float))


def window(t0_ns, n_points, eta):
    points = []
    for i in range(n_points):
        tr = T['geometry_msgs/msg/Transform'](translation=_v3(*eta[:3]), rotation=_quat(*eta[3:]))
        d = i * DT_NS
        points.append(T['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint'](
            transforms=[tr], velocities=[_twist()], accelerations=[_twist()],
            time_from_start=T['builtin_interfaces/msg/Duration'](sec=d // NS, nanosec=d % NS)))
    return T['trajectory_msgs/msg/MultiDOFJointTrajectory'](
        header=_header(t0_ns), joint_names=['base_link_fsd'], points=points)


def write_bag(path, messages, provenance=None, custom=None):
    """messages: list of (topic, msgtype, log_ns, msg); custom: the custom_data to store."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for key, value in (custom or {}).items():
            w.set_custom_data(key, value)
        conns = {}
        if provenance is not None:
            c = w.add_connection('/auv_control/provenance', 'std_msgs/msg/String', typestore=TS)
            w.write(c, 0, TS.serialize_cdr(T['std_msgs/msg/String'](data=json.dumps(provenance)),
                                           'std_msgs/msg/String'))
        for topic, msgtype, ns, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=TS)
            w.write(conns[topic], ns, TS.serialize_cdr(msg, msgtype))
    return path


def synthetic_run(path, *, controller='iagsta', scenario='nominal', e_z=0.02, e_psi_deg=1.0,
                  z_d=0.5, psi_d=0.2, ns='/leonard', extra=(), custom=None):
    """Constant errors e_z (m) and e_psi (deg); tau_z = 10 N, tau_psi = +-1 N m alternating;
    k1.z = 1 + t (growing), k1.psi = 2 (settled); thruster t1 at its 30 N limit for t in [1, 2)."""
    eta = [0.0, 0.0, z_d - e_z, 0.0, 0.0, psi_d - math.radians(e_psi_deg)]
    eta_d = [0.0, 0.0, z_d, 0.0, 0.0, psi_d]
    msgs = [(f'{ns}/reference', 'trajectory_msgs/msg/MultiDOFJointTrajectory', 0, window(0, 31, eta_d)),
            (f'{ns}/reference', 'trajectory_msgs/msg/MultiDOFJointTrajectory', 25 * DT_NS,
             window(25 * DT_NS, 26, eta_d))]
    names = ['e.z', 'e.psi', 'k1.z', 'k1.psi', 'k2.z', 'k2.psi']
    for k in range(N):
        s, t = k * DT_NS, k * 0.1
        tau = [0.0, 0.0, 10.0, 0.0, 0.0, (-1.0) ** k]
        msgs.append((f'{ns}/odometry/ground_truth', 'nav_msgs/msg/Odometry', s, odometry(s, eta)))
        msgs.append((f'{ns}/controller/wrench', 'geometry_msgs/msg/WrenchStamped', s, wrench(s, tau)))
        if k == 10:  # the lockstep handshake re-sends a wrench: still one control sample
            msgs.append((f'{ns}/controller/wrench', 'geometry_msgs/msg/WrenchStamped', s, wrench(s, tau)))
        msgs.append((f'{ns}/controller/internals', 'sensor_msgs/msg/JointState', s, joint_state(
            s, names, position=[e_z, math.radians(e_psi_deg), 1.0 + t, 2.0, 3.0 + 2 * t, 4.0])))
        u1 = 30.0 if 10 <= k < 20 else 5.0
        msgs.append((f'{ns}/thrusters/command', 'sensor_msgs/msg/JointState', s,
                     joint_state(s, ['t1', 't2'], effort=[u1, 0.0])))
    provenance = {'scenario': {'name': scenario, 'duration': 5.0}, 'controller_type': controller,
                  'vehicle_preset': {'name': 'tiny', 'thrusters': LIMITS}, 'git_revision': 'abc123'}
    return write_bag(path, msgs + list(extra), provenance, custom)


def status(ns, **fields):
    return ('/leonard/simulator/status', 'std_msgs/msg/String', ns, T['std_msgs/msg/String'](data=json.dumps(fields)))


def parameter_event(ns, value, *, new=False):
    p = T['rcl_interfaces/msg/Parameter'](name='controller_type', value=T['rcl_interfaces/msg/ParameterValue'](
        type=4, bool_value=False, integer_value=0, double_value=0.0, string_value=value,
        byte_array_value=np.zeros(0, np.uint8), bool_array_value=np.zeros(0, bool),
        integer_array_value=np.zeros(0, np.int64), double_array_value=np.zeros(0), string_array_value=[]))
    ev = T['rcl_interfaces/msg/ParameterEvent'](stamp=_time(ns), node='/leonard/controller',
                                                new_parameters=[p] if new else [],
                                                changed_parameters=[] if new else [p], deleted_parameters=[])
    return ('/parameter_events', 'rcl_interfaces/msg/ParameterEvent', ns, ev)


@pytest.fixture
def bag(tmp_path):
    return synthetic_run(tmp_path / 'run_iagsta')


# --------------------------------------------------------------------------- read_run


def test_read_run_decodes_odometry_reference_wrench_internals_and_thrust(bag):
    run = read_run(bag)
    assert (run.scenario, run.controller) == ('nominal', 'iagsta')
    assert run.truncated is False
    assert run.t == pytest.approx(np.arange(N) * 0.1)
    assert run.eta[:, 2] == pytest.approx(np.full(N, 0.48))
    assert run.eta[:, 5] == pytest.approx(np.full(N, 0.2 - math.radians(1.0)))
    assert run.eta_d[:, 2] == pytest.approx(np.full(N, 0.5))
    assert run.eta_d[:, 5] == pytest.approx(np.full(N, 0.2))
    assert len(run.tau) == N  # the re-sent wrench is one sample
    assert run.tau.values[:, 2] == pytest.approx(np.full(N, 10.0))
    assert set(run.internals) == {'e', 'k1', 'k2'}
    assert run.axes == ('z', 'psi')
    t_k1, k1 = run.internals['k1']['z']
    assert k1 == pytest.approx(1.0 + t_k1)
    assert run.thrust.names == ('t1', 't2')
    assert run.thrust.values.shape == (N, 2)
    assert run.provenance['git_revision'] == 'abc123'
    assert run.counts['/leonard/controller/wrench'] == N + 1
    # the identical re-sent wrench is no double answer; nothing else to report
    assert run.answered_twice == {} and run.failsafe == {} and run.controller_switches == []
    assert run.run_status is None and run.reproducible is None and run.lost is None


# --------------------------------------------------------------------------- run facts


def test_a_stamp_answered_twice_with_different_contents_is_a_warning_with_its_time(tmp_path, capsys):
    s = 14 * DT_NS  # first a failsafe's zeros, then the real command (a step answered after the allocator's timeout)
    extra = [('/leonard/thrusters/command', 'sensor_msgs/msg/JointState', s,
              joint_state(s, ['t1', 't2'], effort=[0.0, 0.0])),
             ('/leonard/thrusters/command', 'sensor_msgs/msg/JointState', s,
              joint_state(s, ['t1', 't2'], effort=[30.0, 0.0]))]
    extra[0][3].header.frame_id = 'failsafe'
    run = read_run(synthetic_run(tmp_path / 'twice', extra=extra))
    assert run.answered_twice == {'thrusters/command': [pytest.approx(1.4)]}
    assert run.failsafe == {'thrusters/command': [pytest.approx(1.4)]}
    assert any('answered twice with different contents' in w and '1.400 s' in w for w in run.warnings)
    assert any('1 failsafe messages' in w and '1.400 s' in w for w in run.warnings)
    res = report.analyze_run(run)
    text = paper.markdown(paper.paper_tables([res]), [res])
    assert 'thrusters/command: stamps answered twice with different contents at 1.400 s' in text
    assert 'thrusters/command: failsafe messages at 1.400 s' in text
    assert analyze.main([str(run.path), '--out', str(tmp_path / 'out')]) == 0
    assert 'answered twice' in capsys.readouterr().err


def test_a_run_marked_not_reproducible_is_flagged_from_its_last_status_message(tmp_path):
    extra = [status(0, reproducible=True, faults=0), status(40 * DT_NS, reproducible=False, faults=2,
                                                           failsafe_commands=3, watchdog_steps=1)]
    run = read_run(synthetic_run(tmp_path / 'status', extra=extra))
    assert run.reproducible is False and run.run_status['faults'] == 2
    assert any('NOT reproducible' in w and 'failsafe commands 3' in w for w in run.warnings)
    res = report.analyze_run(run)
    assert res.reproducible is False
    text = paper.markdown(paper.paper_tables([res]), [res])
    assert '**NOT REPRODUCIBLE**' in text and 'faults 2' in text
    assert json.loads(paper.json_text([res], []))['runs'][0]['reproducible'] is False


def test_the_run_status_and_lost_counts_come_from_custom_data_also_without_metadata_yaml(tmp_path):
    custom = {'auv_control.run_status': json.dumps({'reproducible': True, 'faults': 0}),
              'auv_control.counts': json.dumps({'received': {'/leonard/odometry/ground_truth': N},
                                                'lost': {'/leonard/odometry/ground_truth': 0}})}
    bag = synthetic_run(tmp_path / 'custom', custom=custom)
    (bag / 'metadata.yaml').unlink()  # the MCAP 'rosbag2' metadata record holds the same
    run = read_run(bag)
    assert run.reproducible is True and run.lost == {'/leonard/odometry/ground_truth': 0}
    assert not any('lost' in w or 'reproducible' in w for w in run.warnings)
    res = report.analyze_run(run)
    assert 'Recorder: 0 messages lost.' in paper.markdown(paper.paper_tables([res]), [res])


def test_analyze_warns_when_the_recorder_lost_messages(tmp_path, capsys):
    counts = {'received': {'/leonard/odometry/ground_truth': N - 3}, 'lost': {'/leonard/odometry/ground_truth': 3,
                                                                              '/leonard/controller/wrench': 0}}
    bag = synthetic_run(tmp_path / 'lossy', custom={'auv_control.counts': json.dumps(counts)})
    run = read_run(bag)
    assert run.lost == {'/leonard/odometry/ground_truth': 3, '/leonard/controller/wrench': 0}
    assert any('the recorder lost 3 messages' in w for w in run.warnings)
    assert analyze.main([str(bag), '--out', str(tmp_path / 'out')]) == 0
    assert 'the recorder lost 3 messages' in capsys.readouterr().err
    assert '**Recorder lost messages**' in (tmp_path / 'out' / 'tables.md').read_text()


def test_lost_counts_fall_back_to_counts_json(tmp_path):
    bag = synthetic_run(tmp_path / 'killed')
    (bag / 'counts.json').write_text(json.dumps({'received': {}, 'lost': {'/leonard/reference': 2}}))
    assert read_run(bag).lost == {'/leonard/reference': 2}


def test_a_controller_switched_at_run_time_is_labelled_by_both_types_with_the_switch_time(tmp_path):
    extra = [parameter_event(0, 'iagsta', new=True), parameter_event(25 * DT_NS, 'agsta')]
    run = read_run(synthetic_run(tmp_path / 'switched', controller='iagsta', extra=extra))
    assert run.controller == 'iagsta+agsta'
    assert run.controller_switches == [(pytest.approx(2.5), 'iagsta', 'agsta')]
    assert any('switched from iagsta to agsta at 2.500 s' in w for w in run.warnings)
    res = report.analyze_run(run)
    assert res.controller == 'IAGSTA+AGSTA'
    assert 'controller_type switched from iagsta to agsta at 2.500 s.' in paper.markdown(
        paper.paper_tables([res]), [res])


def test_a_switch_before_the_first_control_sample_labels_the_run_by_the_new_type(tmp_path):
    extra = [parameter_event(0, 'agsta')]  # provenance says iagsta, but agsta ran throughout
    run = read_run(synthetic_run(tmp_path / 'early', controller='iagsta', extra=extra))
    assert run.controller == 'agsta'
    assert run.controller_switches == [(0.0, 'iagsta', 'agsta')]


def test_parameter_events_that_keep_the_type_do_not_relabel_the_run(tmp_path):
    extra = [parameter_event(0, 'iagsta', new=True), parameter_event(30 * DT_NS, 'iagsta')]
    run = read_run(synthetic_run(tmp_path / 'same', controller='iagsta', extra=extra))
    assert (run.controller, run.controller_switches) == ('iagsta', [])


def test_reference_takes_the_latest_window_covering_the_stamp_on_its_exact_grid():
    zeros = np.zeros((3, 6))
    early = Window(np.array([0, 10, 20]), zeros + 1.0, zeros, zeros)
    late = Window(np.array([10, 20, 30]), zeros + 2.0, zeros, zeros)
    eta_d, off_grid = sample_reference([late, early], np.array([0, 10, 20, 30, 40]))
    assert eta_d[:4, 0].tolist() == [1.0, 2.0, 2.0, 2.0]
    assert np.isnan(eta_d[4, 0])
    assert off_grid == 0


def test_a_bag_without_metadata_yaml_is_read_with_a_warning(bag):
    (bag / 'metadata.yaml').unlink()
    run = read_run(bag)
    assert len(run.t) == N
    assert run.truncated is False
    assert any('metadata.yaml' in w for w in run.warnings)


def test_a_truncated_mcap_still_yields_the_earlier_messages_and_a_warning(tmp_path):
    n = 6000  # about 4 MB of odometry: several 1 MiB chunks
    eta = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]
    full = write_bag(tmp_path / 'full', [('/odometry/ground_truth', 'nav_msgs/msg/Odometry', k * DT_NS,
                                          odometry(k * DT_NS, eta)) for k in range(n)])
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = (full / 'full.mcap').read_bytes()
    (cut / 'cut.mcap').write_bytes(data[: len(data) // 2])
    run = read_run(cut)
    assert run.truncated is True
    assert 1000 < len(run.t) < n
    assert run.t_ns.tolist() == [k * DT_NS for k in range(len(run.t))]  # a prefix, nothing invented
    assert any('truncated' in w for w in run.warnings)
    assert any('metadata.yaml' in w for w in run.warnings)


def test_a_missing_bag_raises_bag_error(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        read_run(tmp_path / 'nope')


def test_a_directory_without_mcap_raises_bag_error(tmp_path):
    with pytest.raises(BagError, match=r'no \.mcap file'):
        read_run(tmp_path)


def test_an_empty_mcap_raises_bag_error(tmp_path):
    (tmp_path / 'b.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='empty'):
        read_run(tmp_path)


def test_a_file_that_is_not_mcap_raises_bag_error(tmp_path):
    (tmp_path / 'b.mcap').write_bytes(b'this is not an mcap file at all')
    with pytest.raises(BagError, match='not a readable MCAP'):
        read_run(tmp_path)


def test_a_bag_without_messages_raises_bag_error(tmp_path):
    with Writer(tmp_path / 'empty', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        w.add_connection('/odometry/ground_truth', 'nav_msgs/msg/Odometry', typestore=TS)
    with pytest.raises(BagError, match='no messages'):
        read_run(tmp_path / 'empty')


def test_without_provenance_the_bag_name_names_scenario_and_controller(tmp_path):
    s = 0
    path = write_bag(tmp_path / 'run_x', [('/controller/wrench', 'geometry_msgs/msg/WrenchStamped', s,
                                           wrench(s, [0.0] * 6))])
    run = read_run(path)
    assert (run.scenario, run.controller) == ('run_x', 'run_x')
    assert any('provenance' in w for w in run.warnings)


def test_provenance_falls_back_to_provenance_json_in_the_bag_directory(tmp_path):
    path = write_bag(tmp_path / 'run_y', [('/controller/wrench', 'geometry_msgs/msg/WrenchStamped', 0,
                                           wrench(0, [0.0] * 6))])
    (path / 'provenance.json').write_text(json.dumps({'scenario': 'pushes', 'controller_type': 'pid'}))
    run = read_run(path)
    assert (run.scenario, run.controller) == ('pushes', 'pid')


def test_thrust_limits_come_from_a_preset_named_in_the_provenance(tmp_path):
    names = ['h_port', 'h_stbd', 'h_lat', 'v_fwd', 'v_aft_port', 'v_aft_stbd']  # config/vehicles/leonard.yaml
    path = write_bag(tmp_path / 'run_z', [('/thrusters/command', 'sensor_msgs/msg/JointState', k * DT_NS,
                                           joint_state(k * DT_NS, names, effort=[30.0] * 6)) for k in range(3)],
                     provenance={'vehicle': 'leonard'})
    lo, hi = report.thrust_limits(read_run(path))
    assert lo.tolist() == [-25.0] * 6 and hi.tolist() == [30.0] * 6


def test_synthetic_bags_are_valid_rosbag2_for_rosbags_reader(bag):
    with Reader(bag) as r:
        assert {c.topic for c in r.connections} >= {'/leonard/odometry/ground_truth', '/auv_control/provenance'}


# --------------------------------------------------------------------------- report


def test_run_metrics_match_hand_computed_values(bag):
    res = report.analyze_run(read_run(bag))
    z, psi = res.axes
    assert (z.axis, z.unit, psi.axis, psi.unit) == ('z', 'm', 'psi', 'deg')
    assert res.control_rate_hz == pytest.approx(10.0)
    # e_z = 0.02 m over 5 s: RMSE 0.02, ISE 0.02^2 * 5, IAE 0.02 * 5, ITAE 0.02 * 5^2 / 2
    assert z.metrics.rmse == pytest.approx(0.02)
    assert z.metrics.ise == pytest.approx(0.002)
    assert z.metrics.iae == pytest.approx(0.1)
    assert z.metrics.itae == pytest.approx(0.25)
    assert z.metrics.max_error_after_settle == pytest.approx(0.02)
    assert z.metrics.int == pytest.approx(10.0 * N)  # the duplicate wrench is not counted twice
    assert z.metrics.chattering == pytest.approx(0.0)
    # e_psi = 1 deg (the tables use degrees); tau_psi alternates +-1: 50 jumps of 2 in 5 s
    assert psi.metrics.rmse == pytest.approx(1.0)
    assert psi.metrics.iae == pytest.approx(5.0)
    assert psi.metrics.int == pytest.approx(N)
    assert psi.metrics.chattering == pytest.approx(20.0)
    assert z.k1.growing and not psi.k1.growing
    assert (z.k1.start, z.k1.final, psi.k2.final) == pytest.approx((1.0, 6.0, 4.0))
    assert res.saturation_time == pytest.approx(1.0)  # t1 at 30 N for 10 samples of 0.1 s
    assert z.error_source == report.SOURCE_TRUTH


def test_yaw_error_is_wrapped_across_plus_minus_180_degrees(tmp_path):
    path = synthetic_run(tmp_path / 'wrap', psi_d=math.radians(179.0), e_psi_deg=-2.0)  # psi = -179 deg
    psi = report.analyze_run(read_run(path)).axes[1]
    assert psi.metrics.rmse == pytest.approx(2.0)


def test_tables_have_the_paper_layout_rows_scenario_columns_controller_by_axis(tmp_path):
    runs = [read_run(synthetic_run(tmp_path / 'a', controller='iagsta', e_z=0.02)),
            read_run(synthetic_run(tmp_path / 'b', controller='agsta', e_z=0.04)),
            read_run(synthetic_run(tmp_path / 'c', controller='iagsta', scenario='parametric', e_z=0.01))]
    tables = {t.key: t for t in paper.paper_tables([report.analyze_run(r) for r in runs])}
    rmse = tables['rmse']
    assert rmse.columns == ('IAGSTA Depth', 'IAGSTA Yaw', 'AGSTA Depth', 'AGSTA Yaw')
    assert 'Depth m, Yaw deg' in rmse.note
    assert [s for s, _ in rmse.rows] == ['nominal', 'parametric']
    nominal, parametric = (vals for _, vals in rmse.rows)
    assert nominal == pytest.approx((0.02, 1.0, 0.04, 1.0))
    assert parametric[:2] == pytest.approx((0.01, 1.0))
    assert parametric[2:] == (None, None)  # not run: N.C.
    assert 'N.C.' in paper.markdown(list(tables.values()), [])
    assert '10 Hz' in tables['int'].note
    assert tables['saturation_time'].columns == ('IAGSTA', 'AGSTA')
    assert tables['k1_growing'].rows[0][1][:2] == (True, False)


# --------------------------------------------------------------------------- CLI


def test_analyze_writes_tables_csv_json_and_figures(tmp_path, capsys):
    a = synthetic_run(tmp_path / 'a', controller='iagsta')
    b = synthetic_run(tmp_path / 'b', controller='agsta', e_z=0.04)
    out = tmp_path / 'out'
    assert analyze.main([str(a), str(b), '--out', str(out), '--settle', '1.0']) == 0
    with (out / 'table_rmse.csv').open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ['scenario', 'IAGSTA Depth', 'IAGSTA Yaw', 'AGSTA Depth', 'AGSTA Yaw']
    assert [float(v) for v in rows[1][1:]] == pytest.approx([0.02, 1.0, 0.04, 1.0])
    data = json.loads((out / 'metrics.json').read_text())
    assert data['runs'][0]['axes']['z']['metrics']['int'] == pytest.approx(510.0)
    assert '| nominal |' in (out / 'tables.md').read_text()
    for name in ('a/a_z_tracking.png', 'a/a_psi_gains.png', 'a/a_z_spectrum.png', 'overlay_nominal_z_tracking.png',
                 'overlay_nominal_psi_gains.png', 'overlay_nominal_z_spectrum.png'):
        assert (out / name).read_bytes()[:4] == b'\x89PNG'


def test_analyze_warns_on_a_truncated_bag_and_exits_zero(tmp_path, capsys):
    bag = synthetic_run(tmp_path / 'whole')
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = (bag / 'whole.mcap').read_bytes()
    (cut / 'cut.mcap').write_bytes(data[:-200])  # summary and footer gone, the chunk intact
    assert analyze.main([str(cut), '--out', str(tmp_path / 'out')]) == 0
    err = capsys.readouterr().err
    assert 'WARNING' in err and 'truncated' in err


def test_analyze_exits_2_with_one_line_on_an_unreadable_bag(tmp_path, capsys):
    assert analyze.main([str(tmp_path / 'missing'), '--out', str(tmp_path / 'out')]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert 'no such bag' in err
    assert not (tmp_path / 'out').exists()
