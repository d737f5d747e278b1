"""ament_python package auv_control (also installable with pip).

The node executables are the launchers in scripts/ (signals blocked from the interpreter's
first instruction; docs/runtime.md), not console-script wrappers. `setup.py install` into
its final prefix (what `colcon build` runs; not a wheel's or a package's staging root)
then compiles the node path's numba kernels into the install's cache, so that the first
launch loads them (docs/colcon.md; AUV_BUILD_WARMUP=0 skips it). What the source tree's own
cache holds already (a clone where `./dev` has run) is carried into the install first, and
only the rest is compiled.
"""
import os
import subprocess
import sys
import tempfile
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.install import install

PACKAGE = 'auv_control'
NODE_EXECUTABLES = ('simulator', 'trajectory', 'disturbance', 'controller', 'allocator', 'recorder', 'replay',
                    'viewer')


class InstallAndWarm(install):
    """`install`, the source tree's kernel cache carried over, then `python -m auv_sim.warmup`
    on the installed packages (their cache)."""

    def run(self):
        super().run()
        if self.root:
            return
        from auv_control.runtime.kernel_cache import copy_kernel_cache  # the source tree's (stdlib only)
        carried = copy_kernel_cache(os.path.dirname(os.path.abspath(__file__)), self.install_lib)
        if carried:
            print(f'carried {carried} numba cache file(s) of the source tree into {self.install_lib}', flush=True)
        if os.environ.get('AUV_BUILD_WARMUP', '1') == '0':
            return
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([self.install_lib, os.environ.get('PYTHONPATH', '')]))
        env.pop('NUMBA_CACHE_DIR', None)  # the install's own cache, where its nodes look
        print(f'compiling the numba kernels of the nodes into {self.install_lib} (once per build; '
              'AUV_BUILD_WARMUP=0 skips it) ...', flush=True)
        with tempfile.TemporaryDirectory() as cwd:  # not the source tree: the installed packages
            code = subprocess.call([sys.executable, '-m', 'auv_sim.warmup'], cwd=cwd, env=env)
        if code != 0:
            print(f'warning: the numba warm-up exited {code}: the nodes compile at their first launch',
                  file=sys.stderr)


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
    scripts=[f'scripts/{exe}' for exe in NODE_EXECUTABLES],
    cmdclass={'install': InstallAndWarm},
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='auv_control developers',
    maintainer_email='auv-control@example.com',
    description='IAGSTA AUV control suite for ROS 2 Jazzy',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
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
