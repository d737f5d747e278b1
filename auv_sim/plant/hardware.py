"""One vehicle's thruster and sensor hardware under a plant profile (docs/realism.md): the
state of its delay lines and gyro bias, stepped once per control period by the kernels that
the batch core runs on its lanes (`auv_sim.plant.realism_kernels`). The simulator node owns one;
under `ideal` every stage is skipped and the readings and commands pass unchanged."""
from __future__ import annotations

import numpy as np

from auv_control.model.vehicle import Thrusters
from auv_sim.plant import realism_kernels as RK
from auv_sim.plant.realism import PlantProfile
from auv_sim.plant.sensors import ImuReading, NormalSource


class Hardware:
    """The profile's thruster chain and sensor stages for one vehicle at control period dt."""

    def __init__(self, profile: PlantProfile, dt: float, thrusters: Thrusters) -> None:
        n = thrusters.n
        self.profile = profile
        self.record = RK.profile_record(profile, dt)
        self.f_min = np.ascontiguousarray(np.broadcast_to(thrusters.f_min, (n,)), dtype=float)
        self.f_max = np.ascontiguousarray(np.broadcast_to(thrusters.f_max, (n,)), dtype=float)
        self.thrust_line = np.zeros(self.record.thruster_delay * n)          # T4
        self.sensor_line = np.zeros(RK.sensor_state_len(self.record))        # S6-S8
        self.bias = np.zeros(3)                                               # S4, rad/s

    def thrust_targets(self, command: np.ndarray, k: int) -> np.ndarray:
        """Thrust targets of the first-order lag for the commanded forces of step k (N)."""
        out = np.empty(self.f_min.shape[0])
        RK.thruster_chain_into(self.record, np.ascontiguousarray(command, dtype=float), self.f_min, self.f_max,
                               self.thrust_line, int(k), out)
        return out

    def readings(self, pressure: float, imu: ImuReading, rng: NormalSource, k: int) -> tuple[float, ImuReading]:
        """The readings of step k after the sensor stages (pressure grid, gyro bias, pressure
        hold and latency, IMU latency).
        The bias walk's three normals come from `rng` after the white noise of the step, the
        batch core's layout (`auv_sim.batch.core._noise_counts`)."""
        z = rng.standard_normal(3) if self.record.bias_sd > 0 else np.zeros(3)
        p = np.array([float(pressure)])
        q, w, f = (np.array(a, dtype=float) for a in (imu.orientation, imu.angular_velocity, imu.linear_acceleration))
        RK.sensor_chain_into(self.record, p, q, w, f, np.ascontiguousarray(z, dtype=float), self.bias,
                             self.sensor_line, int(k))
        return float(p[0]), ImuReading(q, w, f)
