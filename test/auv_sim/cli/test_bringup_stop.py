"""bringup's shutdown: a node that ignores SIGINT is killed and reported, not counted as a crash."""
import subprocess
import sys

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
