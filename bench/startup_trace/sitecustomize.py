"""Start-up trace of one node process for bench/startup.py (on PYTHONPATH only in the bench's
warm and cold starts, and only when AUV_STARTUP_TRACE names a directory; nothing else of the
product loads it).

One JSON line per phase mark into ``$AUV_STARTUP_TRACE/<pid>.jsonl``: wall time (time.time(),
comparable across processes), this process's CPU seconds, and the seconds numba spent in
its compiler lock since the last mark (on a warm start: loading cached kernels), by kernel
group (`auv_control.runtime.warmup.kernel_group`). Marks:

* ``process``: the process's start (from /proc/self/stat); ``interpreter``: this module runs
  (site and the .pth files done);
* ``imports``: the first ``rclpy.init`` call (the node module and its imports are loaded);
* ``rclpy_init``: ``rclpy.init`` returned;
* ``participant``: the first node is made (with it, the process's DDS participant);
* ``node``: the executor is made (`auv_control.nodes.common.run_node` makes it once the node
  is built: parameters, publishers, ...);
* ``first_publish``: the node's first message on any topic but rosout and parameter events
  (the simulator's first, after its start-up handshake, is a step's);
* ``first_wrench``: the first non-failsafe message on ``controller/wrench`` (the first control step);
* ``exit``: the process ends (what numba loaded after the last mark);
* ``pub TOPIC``, ``recv TOPIC``: the first message published, or taken by a subscription, on
  each topic (where a start waits for discovery; not phases of the breakdown);
* ``kernels NODE``, ``kernels NODE done``: a node's `load_kernels` begins and ends (numba's
  cache loads of its per-message kernels; a compile after an edit);
* the simulator's start-up handshake (`auv_sim.nodes.start_gate`): ``graph`` (the first
  ``StartGate.ready`` call that found every awaited node in its graph: their names discovered),
  ``report NODE loading`` and ``report NODE`` (the first report of each kind from each node),
  ``gate`` (``ready`` returned True: step 0 goes out).

The wrappers only time calls; they change no argument and no result.
"""
from __future__ import annotations

import atexit
import inspect
import json
import os
import resource
import sys
import time

_DIR = os.environ.get('AUV_STARTUP_TRACE', '')


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _process_start() -> float:
    """Wall time of this process's start (Linux /proc, 1 / CLK_TCK resolution)."""
    with open('/proc/self/stat') as f:
        ticks = int(f.read().rsplit(')', 1)[1].split()[19])
    with open('/proc/uptime') as f:
        up = float(f.read().split()[0])
    return time.time() - up + ticks / os.sysconf('SC_CLK_TCK')


def _process_name() -> str:
    """The module a ``python -m MODULE`` process runs (its last component: controller,
    simulator, bringup ...; the executable of ``-m auv_sim.entry NAME``), else its script's
    name (sys.argv is not set up yet here)."""
    with open('/proc/self/cmdline', 'rb') as f:
        args = [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
    if '-m' in args[:-1]:
        module = args[args.index('-m') + 1]
        if module.endswith('.entry') and args.index('-m') + 2 < len(args):  # python -m auv_sim.entry NAME
            return args[args.index('-m') + 2]
        return module.rsplit('.', 1)[-1]
    script = next((a for a in args[1:] if not a.startswith('-')), 'python')
    return os.path.splitext(os.path.basename(script))[0]


class _Trace:
    def __init__(self, directory: str) -> None:
        self.path = os.path.join(directory, f'{os.getpid()}.jsonl')
        self.name = _process_name()
        self.numba: dict[str, float] = {}   # kernel group -> compiler-lock seconds since the last mark
        self.done: set[str] = set()
        self._lock_depth = 0
        self._lock_t0 = 0.0
        self._lock_group = ''
        self.write('process', _process_start(), 0.0)
        self.mark('interpreter')

    def write(self, phase: str, wall: float, cpu: float) -> None:
        line = {'phase': phase, 'wall': wall, 'cpu': cpu, 'process': self.name, 'numba_s': dict(self.numba)}
        self.numba.clear()
        with open(self.path, 'a') as f:
            f.write(json.dumps(line) + '\n')

    def mark(self, phase: str) -> None:
        if phase not in self.done:
            self.done.add(phase)
            self.write(phase, time.time(), _cpu())

    # numba's compiler lock (cache loads and compiles), outermost acquisitions only
    def lock_start(self) -> None:
        self._lock_depth += 1
        if self._lock_depth == 1:
            self._lock_t0 = time.perf_counter()
            self._lock_group = _dispatcher_group(sys._getframe(1))

    def lock_end(self) -> None:
        self._lock_depth -= 1
        if self._lock_depth == 0:
            g = self._lock_group or 'other'
            self.numba[g] = self.numba.get(g, 0.0) + time.perf_counter() - self._lock_t0


def _dispatcher_group(frame) -> str:
    """The kernel group of the numba dispatcher whose compile() is on the stack (the one
    that took the lock)."""
    while frame is not None:
        disp = frame.f_locals.get('self') if frame.f_code.co_name in ('compile', '_compile_for_args') else None
        py_func = getattr(disp, 'py_func', None)
        if py_func is not None:
            try:
                from auv_control.runtime.warmup import kernel_group
                return kernel_group(f'{py_func.__module__}.{py_func.__qualname__}')
            except Exception:  # noqa: BLE001 - a trace must not break the node
                return 'other'
        frame = frame.f_back
    return ''


def _patch(name: str, module, trace: _Trace) -> None:
    """Wrap what `trace` times in the module ``name`` just executed."""
    if name == 'numba.core.event':
        class LockListener(module.Listener):
            def on_start(self, event) -> None:
                trace.lock_start()

            def on_end(self, event) -> None:
                trace.lock_end()

        module.register('numba:compiler_lock', LockListener())
    elif name == 'rclpy':
        init = module.init

        def traced_init(*a, **k):
            trace.mark('imports')
            try:
                return init(*a, **k)
            finally:
                trace.mark('rclpy_init')

        module.init = traced_init
    elif name == 'rclpy.experimental':  # the suite's EventsExecutor, made once the node is built
        make = module.EventsExecutor

        def traced_events_executor(*a, **k):
            trace.mark('node')
            return make(*a, **k)

        module.EventsExecutor = traced_events_executor
    elif name == 'rclpy.executors':
        init = module.Executor.__init__

        def traced_executor_init(self, *a, **k):
            trace.mark('node')
            return init(self, *a, **k)

        module.Executor.__init__ = traced_executor_init
    elif name == 'rclpy.node':  # the DDS participant is made with a context's first node
        node_init = module.Node.__init__
        create_subscription = module.Node.create_subscription

        def traced_node_init(self, *a, **k):
            trace.mark('participant')
            return node_init(self, *a, **k)

        def traced_create_subscription(self, msg_type, topic, callback, *a, **k):
            def first(*args):
                trace.mark(f'recv {topic}')
                return callback(*args)
            # the callback's signature: rclpy picks by it whether to pass MessageInfo
            first.__signature__ = inspect.signature(callback)  # type: ignore[attr-defined]
            return create_subscription(self, msg_type, topic, first, *a, **k)

        module.Node.__init__ = traced_node_init
        module.Node.create_subscription = traced_create_subscription
    elif name == 'rclpy.publisher':
        publish = module.Publisher.publish

        def traced_publish(self, msg):
            topic = self.topic_name
            if not topic.endswith(('/rosout', '/parameter_events')):
                trace.mark('first_publish')
                trace.mark(f'pub {topic}')
                if topic.endswith('controller/wrench') and getattr(msg.header, 'frame_id', '') != 'failsafe':
                    trace.mark('first_wrench')
            return publish(self, msg)

        module.Publisher.publish = traced_publish
    elif name == 'auv_control.nodes.kernel_load':  # before the node modules import it by name
        load_kernels = module.load_kernels

        def traced_load_kernels(node, *a, **k):
            trace.mark(f'kernels {node.get_name()}')
            try:
                return load_kernels(node, *a, **k)
            finally:
                trace.mark(f'kernels {node.get_name()} done')

        module.load_kernels = traced_load_kernels
    elif name == 'auv_sim.nodes.start_gate':
        ready, on_report = module.StartGate.ready, module.StartGate._on_report

        def traced_ready(self, *a, **k):
            out = ready(self, *a, **k)
            if self.match_since is not None:  # set once every awaited node is in the graph
                trace.mark('graph')
            if out:
                trace.mark('gate')
            return out

        def traced_on_report(self, msg):
            try:
                body = json.loads(msg.data)
                trace.mark(f'report {body["node"]}' + (' loading' if body.get('loading') else ''))
            except Exception:  # noqa: BLE001 - a trace must not break the node
                pass
            return on_report(self, msg)

        module.StartGate.ready = traced_ready
        module.StartGate._on_report = traced_on_report


_PATCHED = ('numba.core.event', 'rclpy', 'rclpy.experimental', 'rclpy.executors', 'rclpy.node', 'rclpy.publisher',
            'auv_control.nodes.kernel_load', 'auv_sim.nodes.start_gate')


class _PatchingLoader:
    """A module's own loader, then `_patch`."""

    def __init__(self, loader, name: str, trace: _Trace) -> None:
        self.loader, self.name, self.trace = loader, name, trace

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module) -> None:
        self.loader.exec_module(module)
        _patch(self.name, module, self.trace)


class _Finder:
    """Meta-path finder: lets the other finders find a module of _PATCHED, then patches it
    once it has executed."""

    def __init__(self, trace: _Trace) -> None:
        self.trace = trace

    def find_spec(self, name, path, target=None):
        if name not in _PATCHED:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, 'find_spec'):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None and spec.loader is not None and hasattr(spec.loader, 'exec_module'):
                spec.loader = _PatchingLoader(spec.loader, name, self.trace)
                return spec
            if spec is not None:
                return spec
        return None


if _DIR and os.path.isdir(_DIR):
    _TRACE = _Trace(_DIR)
    sys.meta_path.insert(0, _Finder(_TRACE))
    atexit.register(_TRACE.mark, 'exit')
