"""The warm-up's hand-off between its two processes (`auv_sim.warmup`): the main process
compiles allocation first, so that the batch core's process, which reaches the bounded path
about a third into its compile, loads it from the cache instead of compiling it too. That
works only while the batch core calls the bounded path with the node path's argument types:
then the cache holds one entry per allocation kernel, whichever process wrote it."""
from __future__ import annotations

import numpy as np

from auv_control.allocation import allocator_kernels as K
from auv_control.allocation.allocator import Allocator
from auv_control.model.vehicle import load_vehicle
from auv_sim.batch.cache import ensure_cached, is_cached
from auv_sim.batch.kernels import run_chunk_k


def _cached_signatures(dispatcher) -> list:
    return [key[0] for key in dispatcher._cache._cache_file._load_index()]


def test_the_batch_core_calls_the_bounded_allocation_with_the_node_paths_types():
    ensure_cached(run_chunk_k)  # the batch core compiled (its own process) if the warm-up has not
    assert is_cached(run_chunk_k)
    th = load_vehicle('leonard').thrusters
    plan = Allocator(th.positions, th.directions, th.f_min, th.f_max).plan()
    u = np.empty(th.n)  # the bounded path on the arrays the node path passes (allocate_into)
    K.allocate_bounded_into(plan.WB, plan.w, plan.lo, plan.hi, plan.active, plan.N, np.full(6, 1e3), u)
    assert K.allocate_bounded_into.stats.cache_hits.total() == 1
    for kernel in (K.allocate_bounded_into, K.bvls_k, K.least_norm_k, K.nnls_k):
        assert len(_cached_signatures(kernel)) == 1, kernel.__name__
