"""Robot description (URDF) of a vehicle preset, ROS-free.

    base_link ──(fixed, roll pi)──> base_link_fsd ──(fixed)──> thruster_<name>  (one per thruster)

`base_link_fsd` carries the hull box (the preset's `hull`, else the thrusters' bounding box)
and the rigid-body inertia; each thruster link sits at the thruster's position in
base_link_fsd with its x axis along the thrust direction, so a positive thrust pushes the
vehicle along +x of `thruster_<name>`. Published latched on `robot_description`
(std_msgs/String) as robot_state_publisher does.
"""
from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from auv_control.model.frames import BASE_LINK, BASE_LINK_FSD

HULL_MARGIN = 0.05      # m added around the thrusters when a preset has no `hull`
THRUSTER_RADIUS = 0.045  # m, visual only
THRUSTER_LENGTH = 0.08   # m, visual only


INERTIA = (('ixx', 0, 0), ('ixy', 0, 1), ('ixz', 0, 2), ('iyy', 1, 1), ('iyz', 1, 2), ('izz', 2, 2))


def thruster_link(name: str) -> str:
    return f'thruster_{name}'


def direction_rpy(d: np.ndarray) -> tuple[float, float, float]:
    """URDF rpy whose rotation Rz(yaw) Ry(pitch) takes the x axis to the unit vector d."""
    d = np.asarray(d, dtype=float) / np.linalg.norm(d)
    return 0.0, math.atan2(-d[2], math.hypot(d[0], d[1])), math.atan2(d[1], d[0])


def hull_size(vehicle) -> np.ndarray:
    """The preset's hull box (m), else the thrusters' bounding box about the origin plus a margin."""
    if vehicle.hull is not None:
        return np.asarray(vehicle.hull, dtype=float)
    return 2.0 * np.max(np.abs(vehicle.thrusters.positions), axis=0) + 2 * HULL_MARGIN


def _f(v) -> str:
    return ' '.join(repr(float(x)) for x in v)


def robot_description(vehicle) -> str:
    """The URDF (XML text) of a VehicleParams."""
    th = vehicle.thrusters
    names = [thruster_link(n) for n in th.names]
    if len(set(names)) != len(names):
        raise ValueError(f'{vehicle.name}: thruster names {list(th.names)} are not unique')
    box = hull_size(vehicle)
    i = vehicle.inertia
    lines = [
        '<?xml version="1.0"?>',
        f'<robot name={quoteattr(vehicle.name)}>',
        f'  <link name="{BASE_LINK}"/>',
        f'  <link name="{BASE_LINK_FSD}">',
        '    <visual>',
        '      <origin xyz="0 0 0" rpy="0 0 0"/>',
        f'      <geometry><box size="{_f(box)}"/></geometry>',
        '      <material name="hull"><color rgba="0.95 0.75 0.1 0.6"/></material>',
        '    </visual>',
        '    <inertial>',
        f'      <origin xyz="{_f(vehicle.r_g)}" rpy="0 0 0"/>',
        f'      <mass value="{float(vehicle.mass)!r}"/>',
        '      <inertia ' + ' '.join(f'{k}="{float(i[a, b])!r}"' for k, a, b in INERTIA) + '/>',
        '    </inertial>',
        '  </link>',
        f'  <joint name="{BASE_LINK}_to_{BASE_LINK_FSD}" type="fixed">',
        f'    <parent link="{BASE_LINK}"/>',
        f'    <child link="{BASE_LINK_FSD}"/>',
        f'    <origin xyz="0 0 0" rpy="{math.pi!r} 0 0"/>',
        '  </joint>',
    ]
    for link, pos, d in zip(names, th.positions, th.directions, strict=True):
        lines += [
            f'  <link name="{link}">',
            '    <visual>',
            f'      <origin xyz="0 0 0" rpy="0 {math.pi / 2!r} 0"/>',  # the cylinder's axis (z) along x
            f'      <geometry><cylinder radius="{THRUSTER_RADIUS}" length="{THRUSTER_LENGTH}"/></geometry>',
            '      <material name="thruster"><color rgba="0.2 0.2 0.2 1"/></material>',
            '    </visual>',
            '  </link>',
            f'  <joint name="{BASE_LINK_FSD}_to_{link}" type="fixed">',
            f'    <parent link="{BASE_LINK_FSD}"/>',
            f'    <child link="{link}"/>',
            f'    <origin xyz="{_f(pos)}" rpy="{_f(direction_rpy(d))}"/>',
            '  </joint>',
        ]
    lines.append('</robot>')
    return '\n'.join(lines) + '\n'
