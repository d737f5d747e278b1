"""The warm-up's compile report names each kernel's group after the module that holds it
(`auv_control.runtime.warmup.kernel_group`): every kernel of both packages has one, and none falls
through to 'other'."""
from __future__ import annotations

import importlib

import pytest
from numba.core.registry import CPUDispatcher

from auv_control.runtime.jit import LazyUfunc
from auv_control.runtime.warmup import GROUPS, kernel_group

KERNEL_MODULES = sorted({mod for _g, mod, _f in GROUPS})


def _kernels(module: str) -> list[str]:
    m = importlib.import_module(module)
    return [f'{module}.{v.py_func.__qualname__}' for v in vars(m).values()
            if isinstance(v, (CPUDispatcher, LazyUfunc)) and v.py_func.__module__ == module]


@pytest.mark.parametrize('module', KERNEL_MODULES)
def test_every_kernel_of_a_kernel_module_has_a_group_of_its_module(module):
    names = _kernels(module)
    assert names, f'{module} holds no kernel: drop it from GROUPS'
    for name in names:
        group = kernel_group(name)
        assert group != 'other', name
        assert module in {mod for g, mod, _f in GROUPS if g == group}, (name, group)
        assert kernel_group(name + '__node') == group  # the node twin reports with its original


def test_groups_tell_the_controller_step_from_estimation_and_the_plant_parts_apart():
    assert kernel_group('auv_control.control.step_kernels.controller_step_into__node').startswith('controller step')
    assert kernel_group('auv_control.estimation.estimator_kernels.levant_k') == 'estimation'
    assert kernel_group('auv_sim.plant.kernels.imu_into') == 'sensors'
    assert kernel_group('auv_sim.plant.kernels.thruster_step_into') == 'thrusters'
    assert kernel_group('auv_sim.plant.kernels.plant_step_into') == 'plant'
    assert kernel_group('auv_sim._probe_caller.caller') == 'other'


def test_every_numba_module_of_the_packages_is_a_kernel_module():
    from pathlib import Path
    root = Path(__file__).resolve().parents[3]
    with_kernels = {'.'.join(p.relative_to(root).with_suffix('').parts)
                    for pkg in ('auv_control', 'auv_sim') for p in (root / pkg).rglob('*.py')
                    if '@njit(' in p.read_text() or '@lazy_vectorize(' in p.read_text()}
    assert with_kernels <= set(KERNEL_MODULES), sorted(with_kernels - set(KERNEL_MODULES))
