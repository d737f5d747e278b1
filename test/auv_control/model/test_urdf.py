"""The robot description (auv_control.model.urdf), parsed and walked with yourdfpy."""
import io

import numpy as np
import pytest
import yourdfpy

from auv_control.errors import ConfigError
from auv_control.model.frames import BASE_LINK, BASE_LINK_FSD
from auv_control.model.urdf import hull_size, robot_description, thruster_link
from auv_control.model.vehicle import load_vehicle, vehicle_from_config

VEHICLES = ['bluerov2_heavy', 'leonard']


def _parse(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)


@pytest.mark.parametrize('name', VEHICLES)
def test_the_urdf_parses_with_every_thruster_at_its_position_and_direction(name):
    v = load_vehicle(name)
    urdf = _parse(robot_description(v))
    assert urdf.validate()
    assert urdf.base_link == BASE_LINK
    assert set(urdf.link_map) == {BASE_LINK, BASE_LINK_FSD, *(thruster_link(n) for n in v.thrusters.names)}
    assert all(j.type == 'fixed' for j in urdf.joint_map.values())
    fsd = urdf.get_transform(BASE_LINK_FSD, BASE_LINK)  # pose of base_link_fsd in base_link
    assert np.allclose(fsd[:3, :3], np.diag([1, -1, -1]), atol=1e-12)
    for n, pos, d in zip(v.thrusters.names, v.thrusters.positions, v.thrusters.directions, strict=True):
        T = urdf.get_transform(thruster_link(n), BASE_LINK_FSD)
        assert np.allclose(T[:3, 3], pos, atol=1e-12)
        assert np.allclose(T[:3, 0], d, atol=1e-12)  # thrust along the link's x axis
    box = urdf.link_map[BASE_LINK_FSD].visuals[0].geometry.box.size
    assert np.allclose(box, hull_size(v))
    inertial = urdf.link_map[BASE_LINK_FSD].inertial
    assert inertial.mass == pytest.approx(v.mass)
    assert np.allclose(inertial.inertia, v.inertia)


def test_a_preset_without_hull_gets_the_thrusters_bounding_box():
    from auv_control.config.paths import load_config_file
    cfg, _ = load_config_file('leonard', 'vehicles', 'vehicle preset')
    cfg = dict(cfg)
    del cfg['hull']
    v = vehicle_from_config(cfg)
    assert np.allclose(hull_size(v), [0.7, 0.6, 0.2])  # 2 max|pos| + 2 * 0.05


def test_a_bad_hull_is_a_clear_error():
    from auv_control.config.paths import load_config_file
    cfg, _ = load_config_file('leonard', 'vehicles', 'vehicle preset')
    with pytest.raises(ConfigError, match="'hull'"):
        vehicle_from_config(dict(cfg, hull=[0.5, 0.0, 0.2]))
