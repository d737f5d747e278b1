"""auv_control.runtime.stop: a signal at any moment of a node process's life ends it with exit 0."""
import subprocess
import sys

# after closing(), a SIGTERM (here sent to itself, as a late launch or test runner would) is
# ignored: Python's finalisation would otherwise reset the handler and let SIGTERM kill the
# process (exit -15) in its last milliseconds
CLOSED = ('import os, signal, time; from auv_control.runtime.stop import STOP; STOP.install(); STOP.closing(); '
          'os.kill(os.getpid(), signal.SIGTERM); time.sleep(0.2); print("alive", flush=True)')
# before the spin, a signal ends the process at once with exit 0 (nothing to close yet)
STARTING = ('import os, signal, time; from auv_control.runtime.stop import STOP; STOP.install(); '
            'os.kill(os.getpid(), signal.SIGTERM); time.sleep(0.2); print("alive", flush=True)')


def _run(code):
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)


def test_a_signal_after_the_clean_stop_is_ignored_and_the_process_exits_0():
    res = _run(CLOSED)
    assert res.returncode == 0 and res.stdout.strip() == 'alive', res.stderr


def test_a_signal_before_the_spin_exits_0_at_once():
    res = _run(STARTING)
    assert res.returncode == 0 and res.stdout.strip() == '', res.stderr


# a teardown that blocks (here: a sleep far past the limit) ends with its stacks and exit 1
# after TEARDOWN_LIMIT, not never
STUCK = ('import time, auv_control.runtime.stop as s; s.TEARDOWN_LIMIT = 0.5; s.STOP.install(); s.STOP.teardown(); '
         'time.sleep(30); print("alive", flush=True)')
# leave(): the exit code as given, buffered output flushed, no finalisation (an atexit hook does not run)
LEAVE = ('import atexit, sys; from auv_control.runtime.stop import STOP; atexit.register(print, "atexit ran"); '
         'sys.stdout.write("flushed"); STOP.leave(3)')


def test_a_blocked_teardown_ends_with_its_stacks_and_exit_1():
    res = _run(STUCK)
    assert res.returncode == 1 and 'alive' not in res.stdout
    assert 'most recent call first' in res.stderr


def test_leave_exits_with_the_code_after_flushing_and_skips_the_finalisation():
    res = _run(LEAVE)
    assert res.returncode == 3 and res.stdout == 'flushed', (res.stdout, res.stderr)


# a signal in the middle of an __init__ (rclpy's RcutilsLogger, seen in test_signals): the
# half-built object's __del__ then fails on the attribute never set; that is the stop's doing
HALF_BUILT = ('import os, signal\nfrom auv_control.runtime.stop import STOP\nSTOP.install()\n'
              'class Half:\n    def __init__(self):\n        self.name = "x"\n'
              '        {interrupt}\n        self.pair = None\n'
              '    def __del__(self):\n        if self.pair:\n            pass\n'
              'try:\n    Half()\nexcept SystemExit:\n    pass\n')


def test_a_half_built_object_left_by_a_start_up_signal_prints_nothing():
    res = _run(HALF_BUILT.format(interrupt='os.kill(os.getpid(), signal.SIGTERM)'))
    assert res.returncode == 0 and res.stderr == '', res.stderr


def test_the_same_failing_del_without_a_signal_is_still_reported():
    res = _run(HALF_BUILT.format(interrupt='raise SystemExit(0)'))
    assert 'AttributeError' in res.stderr and 'pair' in res.stderr, res.stderr


# inside STOP.hold() a signal only sets the flag; the SystemExit(0) comes at the block's end
HOLD = ('import os, signal, time; from auv_control.runtime.stop import STOP; STOP.install()\n'
        'with STOP.hold():\n'
        '    os.kill(os.getpid(), signal.SIGTERM); time.sleep(0.2); print("held", flush=True)\n'
        'print("alive", flush=True)')
# a signal blocked when the process started (a node launcher's) waits for the handlers
BLOCKED = ('import os, signal; signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}); '
           'os.kill(os.getpid(), signal.SIGINT); print("pending", flush=True)\n'
           'from auv_control.runtime.stop import STOP; STOP.install(); print("alive", flush=True)')


def test_a_signal_inside_hold_exits_0_at_the_end_of_the_block():
    res = _run(HOLD)
    assert res.returncode == 0 and res.stdout.split() == ['held'], (res.stdout, res.stderr)


def test_a_signal_blocked_before_the_handlers_is_handled_once_they_are_installed():
    res = _run(BLOCKED)
    assert res.returncode == 0 and res.stdout.split() == ['pending'], (res.stdout, res.stderr)
    assert 'Traceback' not in res.stderr and 'KeyboardInterrupt' not in res.stderr
