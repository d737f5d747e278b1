"""bringup's shutdown: a node that ignores SIGINT is killed and reported, not counted as a crash."""
import subprocess
import sys
import time

from auv_sim.cli.bringup import _stop

IGNORE_SIGINT = ('import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); print("up", flush=True); '
                 'time.sleep(60)')
# its own SIGINT handler: a child inherits an ignored SIGINT, and an earlier test in this worker
# may have left it ignored (STOP.closing() ignores it in a process past its clean stop)
EXIT_ON_SIGINT = ('import signal, time; signal.signal(signal.SIGINT, signal.default_int_handler); '
                  'print("up", flush=True); time.sleep(60)')


def _start(code):
    p = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == 'up'  # its signal handler is installed
    return p


def test_stop_kills_only_the_nodes_that_ignore_sigint():
    procs = {'stuck': _start(IGNORE_SIGINT), 'polite': _start(EXIT_ON_SIGINT)}
    killed = _stop(procs, ['polite', 'stuck'], timeout=2.0)
    assert killed == ['stuck']
    assert procs['stuck'].returncode == -9
    assert procs['polite'].returncode not in (0, -9)  # KeyboardInterrupt: 1


def test_a_child_started_with_die_with_this_process_ends_when_its_parent_is_killed(tmp_path):
    """The parent (a stand-in for bringup) starts a child as bringup starts a node, then is
    SIGKILLed: the child gets SIGTERM from the kernel instead of running on as an orphan."""
    parent = ('import subprocess, sys, time\n'
              'from auv_sim.cli.bringup import die_with_this_process\n'
              f'child = subprocess.Popen([sys.executable, "-c", {EXIT_ON_SIGINT.replace("SIGINT", "SIGTERM")!r}],\n'
              '                         preexec_fn=die_with_this_process(), stdout=subprocess.PIPE, text=True)\n'
              'assert child.stdout.readline().strip() == "up"\n'
              'print(child.pid, flush=True)\n'
              'time.sleep(60)\n')
    p = subprocess.Popen([sys.executable, '-c', parent], stdout=subprocess.PIPE, text=True)
    child = int(p.stdout.readline())
    p.kill()
    p.wait()
    deadline = time.monotonic() + 10.0
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child), 'the child outlived its killed parent'


def _alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(') ')[1][0] != 'Z'  # a zombie (init reaps it) has ended
    except FileNotFoundError:
        return False
