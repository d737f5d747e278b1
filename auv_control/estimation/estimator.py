"""State estimation from pressure + IMU: Levant's robust exact differentiator for depth rate,
and eta / eta_dot assembled for the controller.

A pressure sensor slower than the control loop (docs/realism.md S7-S8: a new MS5837 reading
every ~41 ms, 33 ms old) reaches the estimator as a zero-order hold: the simulator publishes
one FluidPressure per control period (lockstep needs one per tick), repeating the last
completed reading, and every estimator step takes its sample as the current depth. No
prediction is made between readings: the message carries no "new reading" flag (a reading
equal to the last one is no proof, with 10 Pa output steps), and the depth observer's
bandwidth (2 rad/s by default) is far below the hold's 12 rad/s Nyquist rate, so the hold
acts on it as an extra delay of about half a reading period, part of the model gap the
controller faces, as on a vehicle whose driver holds the last reading.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_control.estimation import estimator_kernels as K
from auv_control.model import dynamics_kernels as MK
from auv_control.model.kinematics import cos_theta_checked, euler_from_quat

LEVANT_LAMBDA = K.LEVANT_LAMBDA  # Levant (2003) differentiator constants, as the kernel uses them


def depth_from_pressure(pressure: float, rho: float, gravity: float) -> float:
    """Depth z (m, down) from absolute pressure: the inverse of the sensor model p_atm + rho g z."""
    return MK.depth_from_pressure_k(float(pressure), float(rho), float(gravity))


@dataclass(frozen=True)
class DifferentiatorState:
    """z = [f_hat, f_dot_hat, f_ddot_hat]; initialised on the first sample."""

    z: np.ndarray
    initialised: bool = False


def differentiator_init() -> DifferentiatorState:
    """An uninitialised differentiator."""
    return DifferentiatorState(np.zeros(3), False)


def levant_step(st: DifferentiatorState, f: float, dt: float, L: float) -> DifferentiatorState:
    """One explicit-Euler step of Levant's 2nd-order robust exact differentiator.

    L bounds |f'''| (m/s^3 for depth); the derivative error scales as L^(1/3) noise^(2/3).
    """
    if not st.initialised:
        return DifferentiatorState(np.array([f, 0.0, 0.0]), True)
    z0, z1, z2 = st.z
    z = K.levant_k(float(z0), float(z1), float(z2), float(f), float(dt), float(L))
    return DifferentiatorState(np.array(z), True)


def eta_from_sensors(depth: float, depth_rate: float, orientation: np.ndarray,
                     angular_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eta and eta_dot from depth, its estimated rate, IMU quaternion [w x y z] and body rates.

    Horizontal position and velocity are not measured by these sensors: they are returned as 0.
    """
    q = np.ascontiguousarray(orientation, dtype=float)
    cos_theta_checked(euler_from_quat(q)[1])
    eta, eta_dot = np.empty(6), np.empty(6)
    K.eta_from_sensors_into(float(depth), float(depth_rate), q, np.ascontiguousarray(angular_velocity, dtype=float),
                            eta, eta_dot, np.empty((3, 3)))  # [P eq. 2], angular part
    return eta, eta_dot


@dataclass(frozen=True)
class DepthObserverState:
    """Depth z_hat and depth rate w_hat (NED, m and m/s)."""

    z: float = 0.0
    w: float = 0.0
    initialised: bool = False


def vertical_acceleration(orientation: np.ndarray, specific_force: np.ndarray, gravity: float) -> float:
    """NED vertical acceleration z_ddot = (R f)_z + g from the IMU."""
    return float(K.vertical_acceleration_k(np.ascontiguousarray(orientation, dtype=float),
                                           np.ascontiguousarray(specific_force, dtype=float), float(gravity),
                                           np.empty((3, 3))))


def depth_observer_step(st: DepthObserverState, depth: float, accel_z: float, dt: float,
                        bandwidth: float) -> DepthObserverState:
    """Pressure-depth + accelerometer complementary observer (critically damped, l1 = 2 w0,
    l2 = w0^2): low-lag depth rate without differentiating the pressure noise. `depth` is the
    latest pressure reading, held between the sensor's readings (module docstring)."""
    if not st.initialised:
        return DepthObserverState(depth, 0.0, True)
    z, w = K.depth_observer_k(float(st.z), float(st.w), float(depth), float(accel_z), float(dt), float(bandwidth))
    return DepthObserverState(z, w, True)
