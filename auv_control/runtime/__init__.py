"""Numba set-up, entry points, signal handling and the kernels' warm-up.
`jit`, `stop` and `kernel_cache` (cache files copied between trees) import nothing of the package, `lanes`
(the rows of a lane array) only `jit`; `warmup` may import every core subpackage."""
