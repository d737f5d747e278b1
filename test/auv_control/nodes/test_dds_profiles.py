"""The Fast DDS profiles under config/dds (docs/runtime.md): well-formed, setting what their
comments say, and `use_dds_profile` leaving a profile the user chose alone."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import pytest

from auv_control.nodes.common import DDS_PROFILE_ENV, config_dir, use_dds_profile

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def _seconds(elem) -> float:
    return float(elem.find('f:sec', NS).text) + float(elem.find('f:nanosec', NS).text) * 1e-9


def test_the_simulator_profile_sets_the_default_writers_heartbeat_to_0_2_s():
    root = ET.parse(config_dir() / 'dds' / 'simulator.xml').getroot()
    writer = root.find('f:data_writer', NS)
    assert writer.get('is_default_profile') == 'true'
    assert _seconds(writer.find('f:times/f:heartbeatPeriod', NS)) == pytest.approx(0.2)


def test_the_early_observer_profile_announces_its_participant_every_0_2_s():
    root = ET.parse(config_dir() / 'dds' / 'early_observer.xml').getroot()
    part = root.find('f:participant', NS)
    assert part.get('is_default_profile') == 'true'
    period = part.find('f:rtps/f:builtin/f:discovery_config/f:leaseAnnouncement', NS)
    assert _seconds(period) == pytest.approx(0.2)


@pytest.mark.parametrize('name', ['node', 'simulator'])
def test_node_profiles_announce_the_participant_every_0_2_s_for_its_first_30_s(name):
    root = ET.parse(config_dir() / 'dds' / f'{name}.xml').getroot()
    part = root.find('f:participant', NS)
    assert part.get('is_default_profile') == 'true'
    initial = part.find('f:rtps/f:builtin/f:discovery_config/f:initialAnnouncements', NS)
    period, count = _seconds(initial.find('f:period', NS)), int(initial.find('f:count', NS).text)
    assert period == pytest.approx(0.2) and count * period == pytest.approx(30.0)
    assert part.find('f:rtps/f:builtin/f:discovery_config/f:leaseAnnouncement', NS) is None  # then 3 s


def test_use_dds_profile_sets_the_packaged_file_unless_one_is_chosen(monkeypatch, tmp_path):
    monkeypatch.delenv(DDS_PROFILE_ENV, raising=False)
    use_dds_profile('simulator')

    assert os.environ[DDS_PROFILE_ENV] == str(config_dir() / 'dds' / 'simulator.xml')
    mine = tmp_path / 'mine.xml'
    monkeypatch.setenv(DDS_PROFILE_ENV, str(mine))
    use_dds_profile('simulator')
    assert os.environ[DDS_PROFILE_ENV] == str(mine)
