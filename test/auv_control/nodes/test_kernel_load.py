"""`auv_control.nodes.kernel_load`: a node loading kernels that compile says so (one stderr
line naming the group when the compile starts, one log line with the seconds when done); a
node loading compiled kernels says nothing."""
from __future__ import annotations

from numba import njit

from auv_control.nodes.kernel_load import CompileReport, load_kernels
from auv_control.runtime.jit import compile_log


class _Node:
    """What load_kernels uses of an rclpy node: its name and logger."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def get_name(self) -> str:
        return 'probe'

    def get_logger(self):
        return self

    def info(self, msg: str) -> None:
        self.lines.append(msg)


def test_a_group_that_compiles_says_so_and_a_compiled_one_is_silent(capsys, monkeypatch):
    monkeypatch.setattr(compile_log, 'announce', True)

    @njit
    def first(x):
        return x + 1.0

    @njit
    def second(x):
        return first(x) * 2.0

    node = _Node()
    load_kernels(node, 'the probe kernels', lambda: (first(1.0), second(1.0)))
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith('[probe] compiling numba kernels of the probe kernels (')
    assert '.first first;' in err[0]
    assert len(node.lines) == 1 and node.lines[0].startswith('compiled 2 numba kernel(s) of the probe kernels in ')
    assert '(other ' in node.lines[0]  # the compile seconds per kernel group (auv_control.runtime.warmup.kernel_group)
    assert compile_log.announce  # the process's own compile line is back for later compiles

    load_kernels(node, 'the probe kernels', lambda: (first(2.0), second(2.0)))  # compiled: nothing said
    assert capsys.readouterr().err == '' and len(node.lines) == 1


def test_inside_the_construction_report_one_line_each_and_the_group_of_the_first_compile(capsys, monkeypatch):
    monkeypatch.setattr(compile_log, 'announce', True)

    @njit
    def before(x):
        return x * 3.0

    @njit
    def inside(x):
        return x * 4.0

    node = _Node()
    with CompileReport('ProbeNode', 'its start-up') as report:  # as run_node builds a node
        before(1.0)  # compiled by the constructor before its load_kernels
        load_kernels(node, 'the probe kernels', lambda: inside(1.0))
    report.done(node.get_logger())
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith('[ProbeNode] compiling numba kernels of its start-up (')
    assert len(node.lines) == 1 and node.lines[0].startswith('compiled 2 numba kernel(s) of its start-up in ')

    @njit
    def later(x):
        return x * 5.0

    with CompileReport('ProbeNode', 'its start-up') as report:
        load_kernels(node, 'the probe kernels', lambda: later(1.0))  # the first compile: its group named
    report.done(node.get_logger())
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith('[probe] compiling numba kernels of the probe kernels (')
    assert len(node.lines) == 2 and node.lines[1].startswith('compiled 1 numba kernel(s) of the probe kernels in ')


def test_a_quiet_process_prints_no_compile_line(capsys, monkeypatch):
    monkeypatch.setattr(compile_log, 'announce', False)  # AUV_QUIET_COMPILE

    @njit
    def third(x):
        return x - 1.0

    node = _Node()
    load_kernels(node, 'the probe kernels', lambda: third(1.0))
    assert capsys.readouterr().err == '' and len(node.lines) == 1
