"""Wrench to thruster forces: the allocation, saturation and thruster faults.
May import `errors` and `runtime.jit`."""
