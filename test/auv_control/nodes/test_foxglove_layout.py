"""config/foxglove/auv_control.json: a well-formed layout whose panels show what the viewer serves."""
import json
import re
from pathlib import Path

import pytest
import yaml

from auv_control.nodes.viewer_core import VIEW_TOPICS, typestore

ROOT = Path(__file__).resolve().parents[3]
LAYOUT = json.loads((ROOT / 'config' / 'foxglove' / 'auv_control.json').read_text())
SERVED = {'/' + t.lstrip('/'): msgtype for t, msgtype in VIEW_TOPICS.items()}
PATH = re.compile(r'^(?P<topic>/[\w/]+?)\.(?P<fields>.+)$')


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def _series():
    for pid, cfg in LAYOUT['configById'].items():
        for s in cfg.get('paths', []):
            yield pid, s


def _resolve(msgtype: str, fields: str) -> None:
    """Walk a Foxglove message path (fields, [i] indices, a trailing @modifier) through the schema."""
    ts = typestore()
    for part in fields.split('.'):
        if part.startswith('@'):
            assert part in ('@rpy', '@degrees', '@abs', '@negative'), part
            continue
        name = re.sub(r'\[\d+\]$', '', part)
        if msgtype == 'geometry_msgs/msg/Quaternion' and name in ('roll', 'pitch', 'yaw'):
            continue  # the fields of @rpy
        defs = dict(ts.fielddefs[msgtype][1])
        assert name in defs, f'{name} not in {msgtype}'
        kind = defs[name]
        while kind[0] in (3, 4):  # array, sequence: the element type
            kind = kind[1][0]
        msgtype = kind[1] if kind[0] == 2 else ''


def test_every_panel_is_in_the_tree_and_every_leaf_has_a_config():
    assert sorted(_leaves(LAYOUT['layout'])) == sorted(LAYOUT['configById'])


def test_the_3d_panel_shows_vehicle_path_and_thrust_in_odom_ned():
    (cfg,) = [c for pid, c in LAYOUT['configById'].items() if pid.startswith('3D!')]
    assert cfg['followTf'] == 'odom_ned'
    for topic in ('/robot_description', '/reference/path', '/thrusters/markers'):
        assert cfg['topics'][topic]['visible'], topic
        assert topic in SERVED
    assert cfg['layers']['urdf']['topic'] == '/robot_description'


@pytest.mark.parametrize('pid,series', list(_series()), ids=lambda v: v if isinstance(v, str) else v['label'])
def test_every_plotted_path_resolves_in_a_served_schema(pid, series):
    m = PATH.match(series['value'])
    assert m, series['value']
    assert m['topic'] in SERVED, m['topic']
    _resolve(SERVED[m['topic']], m['fields'])


def test_internals_indices_name_the_quantities_of_the_default_axes():
    from auv_control.nodes.controller import INTERNALS
    params = yaml.safe_load((ROOT / 'config' / 'params' / 'controller.yaml').read_text())
    axes = params['/**/controller']['ros__parameters']['axes']
    names = [f'{q}.{a}' for q in INTERNALS for a in axes]  # the order of controller/internals
    checked = 0
    for _pid, s in _series():
        m = re.match(r'^/controller/internals\.position\[(\d+)\]$', s['value'])
        if m:
            assert names[int(m[1])] in s['label'], (s['label'], names[int(m[1])])
            checked += 1
    assert checked >= 6  # e, k1, k2 of both axes


def test_diagnostics_panel_reads_the_diagnostics_topic():
    (cfg,) = [c for pid, c in LAYOUT['configById'].items() if pid.startswith('DiagnosticSummary!')]
    assert cfg['topicToRender'] in SERVED
