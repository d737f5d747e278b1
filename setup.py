"""ament_python package auv_control (also installable with pip)."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'auv_control'


def tree(src: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under src into share/auv_control/src."""
    out = []
    for root, _dirs, files in os.walk(src):
        paths = [os.path.join(root, f) for f in files]
        if paths:
            out.append((os.path.join('share', PACKAGE, root), paths))
    return out


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        *tree('config'),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='auv_control developers',
    maintainer_email='auv-control@example.com',
    description='IAGSTA AUV control suite for ROS 2 Jazzy',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'simulator = auv_sim.entry:simulator',
            'trajectory = auv_control.runtime.entry:trajectory',
            'disturbance = auv_sim.entry:disturbance',
            'controller = auv_control.runtime.entry:controller',
            'allocator = auv_control.runtime.entry:allocator',
            'recorder = auv_control.runtime.entry:recorder',
            'replay = auv_control.runtime.entry:replay',
            'viewer = auv_control.runtime.entry:viewer',
            'bringup = auv_sim.cli.bringup:main',
            'analyze = auv_control.cli.analyze:main',
            'paper = auv_sim.cli.paper:main',
            'closed_loop = auv_sim.cli.closed_loop:main',
            'campaign = auv_sim.cli.campaign:main',
            'tune = auv_sim.cli.tune:main',
            'screen = auv_sim.cli.screen:main',
        ],
    },
)
