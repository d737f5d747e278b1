"""Session set-up: numba kernels compiled and cached before any test starts node processes
(a no-op when `./dev test` has already run the warm-up)."""


def pytest_sessionstart(session):
    from auv_control.warmup import warm
    warm(batch=True)
