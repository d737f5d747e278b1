"""The vehicle: its presets, M C D g [P eqs. 1-11], kinematics, frames and robot description.
May import `errors`, `config` and `runtime.jit`."""
