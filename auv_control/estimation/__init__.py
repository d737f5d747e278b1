"""Depth, depth rate and attitude from the sensors, and the checks of a sensor sample.
May import `model`, `config`, `errors` and `runtime.jit`."""
