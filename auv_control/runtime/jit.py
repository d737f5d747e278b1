"""numba set-up shared by every kernel module; imported before anything is compiled.

* JIT options: `JIT` for kernels; for the helpers of their hot loops `JIT_INLINE` (numba's IR-level inlining) or
  `JIT_CALLED` (LLVM-level inlining, ``forceinline``). numba's IR inlining re-runs its front end (bytecode to
  IR, then typing) for every copy: a helper inlined at 72 call sites of the batch core's call tree was 72
  front-end runs, and the 451 copies of that tree were 52 % of its compile time. A `JIT_CALLED` helper is typed
  and lowered once per signature, and LLVM inlines it into every caller, so the lane loops are the same
  straight-line SIMD code and round the same (the same instructions, contracted to FMA the same way:
  test_ideal_unchanged). It suits the small leaves used many times and the big helpers used a few times (the
  dynamics, 5 copies). Not for deep chains: LLVM re-optimises an inlined helper in the library of every caller
  up the chain (everything `JIT_CALLED` made LLVM 74 % of a longer compile). The batch core's cached object
  rounds differently from the code its compiling process runs (there the tile function's own library, optimised
  once less): every process loads it from the cache instead (`auv_sim.batch.cache`).
* Node entry points (`node_entries`): the single-vehicle kernels that the public core
  functions (and so the ROS nodes) call from Python are compiled without numba's IR-level
  inlining of the big helpers marked `node_called`. `inline='always'` makes numba type the
  whole call tree as one function, with a copy of a helper per call site (plant_step_into:
  4 RK4 stages, each a copy of the dynamics); that took 15-46 s of numba front-end work per
  node kernel, for 1-2 s of LLVM. On the node path a marked helper is compiled once per
  signature and called. The batch core keeps the forced inlining everywhere (its lane loops
  must be straight-line code for SIMD). A marked helper must be a clean rounding boundary:
  it returns results of its own additions, selects or library calls, never a bare product
  that a caller adds to (inlined, LLVM would fuse the two into one FMA; called, it cannot),
  so the node path rounds exactly as with everything inlined (test_node_twins checks it).
* Lazy ufuncs (`lazy_vectorize`): a numba @vectorize ufunc is built when the module is imported, and building
  one from the cache still compiles its ufunc loop wrapper with LLVM (the 8 of the two packages, with
  scipy.optimize, were half of a node module's import CPU time: 1.0-1.3 s before, 0.5 s after,
  bench/startup.py). The ufuncs that only Python callers use (`auv_control.control.gsta`, never a node's control
  loop) are built at their first call instead, from the same cache entry: the same ufunc.
* One signature per argument types (`compile_for_types`): numba compiles a kernel called from another with
  constant arguments once per constant value (`mat_row_s` had 48 signatures, one per matrix and row; 122 of the
  189 cached signatures were such copies). A package kernel is compiled for the types of its arguments; inlined,
  LLVM folds the constants as before (the same bits: test_ideal_unchanged, test_node_twins); it takes about a
  fifth off the node path's compile CPU (measured, `compile_for_types`).
* 512-bit vectors on AVX-512 CPUs (`prefer_512_bit_vectors`, numba's CPU features setting).
* Compile reports: the first kernel a process compiles (a cache miss: first run after an install or a kernel
  edit) prints one line to stderr, so a node that compiles for seconds says so; `compile_log` keeps the seconds
  per compiled kernel (`auv_control.runtime.warmup` and `auv_sim.warmup` print them per group).
* Cache invalidation: numba's on-disk cache checks only the source file of the cached function, not the kernels
  and constants it takes from other files (https://github.com/numba/numba/issues/1833), so an edit of
  `auv_control/model/dynamics_kernels.py` would leave the cached batch core running the old maths. The locators
  below stamp every cache entry of the two packages with a hash of the source of the kernel's module and of
  every module of the two packages that it imports, directly or through others (`sources_stamp`), so an edit
  there recompiles the kernels that may see it, and an edit elsewhere (a node, the bag format, the batch core's
  Python side) recompiles none. (`auv_sim`, the lab, is named here but not imported: its kernels inline this
  package's, so an edit of this package must invalidate their cache.)
"""
from __future__ import annotations

import functools
import hashlib
import os
import re
import sys
import time
import types
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from numba.core import caching
from numba.core import config as _numba_config
from numba.core import event as numba_event

# 'contract' lets LLVM fuse a * b + c into one FMA instruction (one rounding instead of two):
# 1.2x on the batch core. No other fast-math flag: no reassociation, NaN and Inf kept.
# numba.core.config sets its attributes at run time (from the environment): untyped for mypy
config: Any = _numba_config

JIT: dict[str, Any] = dict(cache=True, error_model='numpy', fastmath={'contract'})
JIT_INLINE: dict[str, Any] = dict(JIT, inline='always')  # numba IR-level inlining
JIT_CALLED: dict[str, Any] = dict(JIT, forceinline=True)

_ROOT = Path(__file__).resolve().parents[2]
_PACKAGES = ('auv_sim', 'auv_control')
_IMPORT = re.compile(r'^[ \t]*(?:from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^#\n]+)'
                     r'|import[ \t]+([^#\n]+))', re.M)


def prefer_512_bit_vectors() -> None:
    """On AVX-512 CPUs LLVM uses 256-bit vectors unless told otherwise; the lane kernels ran
    1.09x faster with 512-bit ones (the batch core, on an AVX-512 CPU, 2026-12-12; on an AVX2
    CPU, such as the EPYC of docs/performance.md, this is a no-op). Sets the documented
    NUMBA_CPU_FEATURES setting (``config.CPU_FEATURES``), unless the user has: numba reads it
    once, when its CPU target builds the target machine at the process's first compile, so a
    process that compiled before importing this module keeps the host's features (then this has
    no effect, and the cache key, which names the target machine's features, stays consistent).
    Vector width changes no result. test_jit_internals checks that the setting reaches the
    target machine."""
    import llvmlite.binding as llvm
    if config.CPU_FEATURES is not None:
        return
    features = llvm.get_host_cpu_features().flatten()
    if '+avx512f' in features.split(','):
        config.CPU_FEATURES = features + ',-prefer-256-bit'


def compile_for_types() -> None:
    """A package kernel called from a kernel is compiled for the types of its arguments, not
    for the constant values among them (numba's Literal types): numba's dispatcher compiles
    the types its caller's typing passes, literal ones included, in ``get_call_template``
    (no public option; numba is pinned and test_jit_internals checks the hook). Kernels of
    other packages keep numba's behaviour.

    Measured benefit (the node path and API pass into an empty cache, one process, the same
    window, 2026-12-23, load 15-22): 62.1 and 65.5 CPU s with it, 79.5 CPU s without; 162
    kernels and overloads compiled instead of 230 (docs/performance.md)."""
    from numba.core import types as nbtypes
    from numba.core.dispatcher import Dispatcher
    original = Dispatcher.get_call_template
    if getattr(original, 'for_types', False):
        return

    def get_call_template(self, args, kws):
        if self.py_func.__module__.split('.')[0] in _PACKAGES:
            args = tuple(nbtypes.unliteral(a) for a in args)
            kws = {k: nbtypes.unliteral(v) for k, v in kws.items()}
        return original(self, args, kws)

    get_call_template.for_types = True  # type: ignore[attr-defined]
    Dispatcher.get_call_template = get_call_template  # type: ignore[method-assign]


def defer_blas_import() -> None:
    """numba's array maths module, loaded with a process's first kernel (compiled or from the
    cache), learns at its import whether BLAS is there by importing scipy.linalg: 0.2-0.26 CPU s
    in every node process (most of it scipy's array-API layer), although only the allocation
    kernels call BLAS. Here that check only asks whether scipy is installed; scipy.linalg is
    imported where BLAS is used: numba's helper imports ``scipy.linalg.cython_blas`` at the
    first BLAS call, and compiling a BLAS call runs numba's full check (the LAPACK integer
    width included), as before. numba is pinned; test_jit_internals checks both halves.

    Measured benefit (a fresh process's first plant step, its kernels from the cache, 5 runs
    each, alternating, 2026-12-24, load 16): median 0.26 CPU s with it, 0.49 CPU s without."""
    if 'numba.np.arraymath' in sys.modules:
        return
    import importlib.util

    import numba.np.linalg as linalg
    full_check = linalg.ensure_blas

    def scipy_installed() -> None:
        if importlib.util.find_spec('scipy') is None:
            raise ImportError('scipy 0.16+ is required for linear algebra')

    linalg.ensure_blas = scipy_installed
    try:
        import numba.np.arraymath as arraymath
    finally:
        linalg.ensure_blas = full_check
    arraymath.ensure_blas = full_check  # bound by its `from ... import` while the probe was in place


def _module_file(module: str) -> Path | None:
    """The source of a module of the two packages (a package: its __init__.py); None if none."""
    if module.split('.')[0] not in _PACKAGES:
        return None
    base = _ROOT.joinpath(*module.split('.'))
    return next((f for f in (base.with_suffix('.py'), base / '__init__.py') if f.is_file()), None)


@functools.lru_cache(maxsize=None)
def _imports(module: str) -> frozenset[str]:
    """The modules of the two packages that the source of `module` imports anywhere in its
    code (the packages of a dotted name too: their __init__ runs first)."""
    f = _module_file(module)
    if f is None:
        return frozenset()
    package = module if f.name == '__init__.py' else module.rpartition('.')[0]
    names: set[str] = set()
    for frm, what, plain in _IMPORT.findall(f.read_text()):
        if plain:
            names.update(n.split(' as ')[0].strip() for n in plain.split(','))
            continue
        dots = len(frm) - len(frm.lstrip('.'))
        base = frm.lstrip('.')
        if dots:
            base = '.'.join([*package.split('.')[:len(package.split('.')) - dots + 1], *([base] if base else [])])
        names.add(base)
        names.update(f'{base}.{n.split(" as ")[0].strip()}' for n in what.strip('()').split(',') if n.strip())
    out: set[str] = set()
    for n in names:
        parts = n.split('.')
        out.update('.'.join(parts[:i]) for i in range(1, len(parts) + 1))
    return frozenset(m for m in out if m != module and _module_file(m) is not None)


@functools.lru_cache(maxsize=None)
def sources_stamp(module: str) -> bytes:
    """sha256 of the sources (paths relative, contents) of `module` and of every module of the
    two packages it imports, directly or through others: what a kernel of `module` can call
    or read a constant from."""
    parts = module.split('.')
    seen, todo = set(), ['.'.join(parts[:i]) for i in range(1, len(parts) + 1)]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(_imports(m))
    h = hashlib.sha256()
    for f in sorted(f for f in map(_module_file, seen) if f is not None):
        h.update(f.relative_to(_ROOT).as_posix().encode() + b'\0' + f.read_bytes())
    return h.digest()


class _PackageStamp:
    """Locator mixin: serves only functions of the two packages, stamped with the
    `sources_stamp` of their module."""

    _module: str

    @classmethod
    def from_function(cls, py_func, py_file):
        path = Path(py_file).resolve()
        if not path.is_relative_to(_ROOT) or path.relative_to(_ROOT).parts[0] not in _PACKAGES:
            return None
        self = super().from_function(py_func, py_file)  # type: ignore[misc]  # a mixin before a numba locator
        if self is not None:  # the module by its file (a kernel of __main__ too)
            parts = path.relative_to(_ROOT).with_suffix('').parts
            self._module = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        return self

    def get_source_stamp(self):
        return sources_stamp(self._module)


class PackageUserProvidedLocator(_PackageStamp, caching.UserProvidedCacheLocator):
    """NUMBA_CACHE_DIR, when set."""


class PackageInTreeLocator(_PackageStamp, caching.InTreeCacheLocator):
    """__pycache__ next to the sources."""


class PackageUserWideLocator(_PackageStamp, caching.UserWideCacheLocator):
    """The user's cache directory, when the sources are not writable."""


#: numba's default cache locators (numba.core.caching), in numba's order: the fallbacks for
#: functions outside the two packages. numba keeps that list in a private attribute
#: (``CacheImpl._locator_classes``); test_jit_internals checks that this copy equals it.
NUMBA_LOCATORS = ('UserProvidedCacheLocator', 'InTreeCacheLocator', 'UserWideCacheLocator', 'IPythonCacheLocator',
                  'ZipCacheLocator')


def use_package_locators() -> None:
    """Put the locators above first in numba's list (the documented NUMBA_CACHE_LOCATOR_CLASSES
    setting), unless the user has set it. Not a speed patch: without it the cache serves a
    kernel compiled before an edit of a kernel it calls from another module (test_jit_cache)."""
    if config.CACHE_LOCATOR_CLASSES:
        return
    ours = [f'{__name__}.{c.__name__}' for c in (PackageUserProvidedLocator, PackageInTreeLocator,
                                                  PackageUserWideLocator)]
    config.CACHE_LOCATOR_CLASSES = ','.join(ours + [n for n in NUMBA_LOCATORS if hasattr(caching, n)])


def _is_package_kernel(v) -> bool:
    from numba.core.registry import CPUDispatcher
    return isinstance(v, CPUDispatcher) and v.py_func.__module__.split('.')[0] in _PACKAGES


_NODE_CALLED: set[int] = set()                 # ids of the helpers the node path calls, not inlines
_TWINS: dict[int, object] = {}                 # id(original dispatcher) -> node twin
_TWIN_GLOBALS: dict[str, dict] = {}            # module -> globals of its twins
_ORIGINAL_GLOBALS: dict[str, dict] = {}        # module -> its globals before node_entries rebound names


def node_called(dispatcher):
    """Decorator (outside @njit): on the node path this helper is called, not inlined by numba
    (`node_twin`); the batch core still inlines it. Returns the dispatcher unchanged."""
    _NODE_CALLED.add(id(dispatcher))
    return dispatcher


def node_twin(dispatcher):
    """The node twin of a package kernel: the same Python function (same code, defaults) in a
    copy of its module's globals where every package kernel is a twin too, with the original's
    options except that a `node_called` helper is not inlined (compiled once per signature
    and called; LLVM may still inline it). Cached under the name `<name>__node`."""
    twin = _TWINS.get(id(dispatcher))
    if twin is not None:
        return twin
    f = dispatcher.py_func
    module = f.__module__
    g = _TWIN_GLOBALS.get(module)
    fill = g is None
    if g is None:
        g = _TWIN_GLOBALS[module] = {}
    fn = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
    fn.__qualname__ = f'{f.__qualname__}__node'
    fn.__module__ = module
    fn.__doc__ = f.__doc__
    from numba import njit
    opts = dict(JIT) if id(dispatcher) in _NODE_CALLED else dict(JIT, **{
        k: v for k, v in dispatcher.targetoptions.items() if k in ('inline', 'forceinline')})
    twin = _TWINS[id(dispatcher)] = njit(**opts)(fn)
    if fill:
        original = _ORIGINAL_GLOBALS.get(module, vars(sys.modules[module]))
        g.update({k: node_twin(v) if _is_package_kernel(v) else v for k, v in original.items()})
    return twin


def is_node_twin(dispatcher) -> bool:
    """True for a dispatcher made by `node_twin`."""
    return any(t is dispatcher for t in _TWINS.values())


def node_entries(namespace: dict, names: Iterable[str]) -> None:
    """Rebind `names` in a kernel module's namespace (its globals()) to their `node_twin`, for
    the callers from Python. A kernel of the module that stays as it is may not call one of
    them (it would call the twin, not inline the original): checked here."""
    names = tuple(names)
    module = namespace['__name__']
    _ORIGINAL_GLOBALS[module] = dict(namespace)
    for k, v in namespace.items():
        if _is_package_kernel(v) and k not in names:
            used = set(names) & set(v.py_func.__code__.co_names)
            if used:
                raise RuntimeError(f'{module}.{k} calls {sorted(used)}: make it a node entry too, or keep those')
    for name in names:
        namespace[name] = node_twin(namespace[name])


class LazyUfunc:
    """A numba @vectorize ufunc of `py_func` built at its first call (see `lazy_vectorize`);
    calls, `reduce`, `outer` ... go to that ufunc. Not callable from numba kernels (they call
    the scalar helpers)."""

    def __init__(self, signatures: list[str], options: dict, py_func) -> None:
        functools.update_wrapper(self, py_func)
        self.py_func = py_func
        self._signatures = signatures
        self._options = options
        self._ufunc = None

    @property
    def ufunc(self):
        """The numba ufunc, built (or loaded from the cache) on first use."""
        if self._ufunc is None:
            from numba import vectorize
            self._ufunc = vectorize(self._signatures, **self._options)(self.py_func)
        return self._ufunc

    def __call__(self, *args, **kwargs):
        return self.ufunc(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith('_'):
            raise AttributeError(name)
        return getattr(self.ufunc, name)


def lazy_vectorize(signatures: list[str], **options):
    """Decorator: numba's ``@vectorize(signatures, **options)``, built at the first call."""
    return lambda py_func: LazyUfunc(signatures, options, py_func)


class CompileReporter(numba_event.Listener):
    """numba "numba:compile" events (fired on a cache miss only, not on a cache load): one
    stderr line at the first compile of the process, (qualified name, seconds) of every
    outermost compile in `log` (nested compiles count in their caller's seconds), and of every
    compile, nested ones too, its own seconds (without those of the compiles nested in it) in
    `own`: the sum of `own` is that of `log`."""

    def __init__(self) -> None:
        self.log: list[tuple[str, float]] = []
        self.own: list[tuple[str, float]] = []
        self.announce = os.environ.get('AUV_QUIET_COMPILE', '') == ''
        self._started: list[list[float]] = []  # per open compile: start, seconds of the nested ones

    def on_start(self, event) -> None:
        if not self._started and not self.log and self.announce:
            name = _kernel_name(event.data['dispatcher'])
            print(f'[{Path(sys.argv[0]).name or "python"}] compiling numba kernels ({name} first; once per '
                  f'install or kernel edit, cached after) ...', file=sys.stderr, flush=True)
        self._started.append([time.perf_counter(), 0.0])

    def on_end(self, event) -> None:
        t0, nested = self._started.pop()
        t = time.perf_counter() - t0
        name = _kernel_name(event.data['dispatcher'])
        self.own.append((name, t - nested))
        if self._started:
            self._started[-1][1] += t
        else:
            self.log.append((name, t))


def _kernel_name(dispatcher) -> str:
    f = dispatcher.py_func
    return f'{f.__module__}.{f.__qualname__}'


compile_log = CompileReporter()
numba_event.register('numba:compile', compile_log)
prefer_512_bit_vectors()
compile_for_types()
defer_blas_import()
use_package_locators()
