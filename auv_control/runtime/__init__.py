"""Numba set-up, entry points, signal handling and the kernels' warm-up.
`jit` and `stop` import nothing of the package; `warmup` may import every core subpackage."""
