"""State estimation from pressure + IMU: Levant's robust exact differentiator for depth rate,
and eta / eta_dot assembled for the controller."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_sim.kinematics import Tzyx, euler_from_quat

# Levant (2003) second-order differentiator constants (non-recursive form).
LEVANT_LAMBDA = (2.0, 2.12, 1.1)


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
    l2, l1, l0 = LEVANT_LAMBDA
    e = z0 - f
    s = np.sign(e)
    a = abs(e)
    d0 = -l2 * L ** (1 / 3) * a ** (2 / 3) * s + z1
    d1 = -l1 * L ** (2 / 3) * a ** (1 / 3) * s + z2
    d2 = -l0 * L * s
    return DifferentiatorState(np.array([z0 + dt * d0, z1 + dt * d1, z2 + dt * d2]), True)


def eta_from_sensors(depth: float, depth_rate: float, orientation: np.ndarray,
                     angular_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """eta and eta_dot from depth, its estimated rate, IMU quaternion [w x y z] and body rates.

    Horizontal position and velocity are not measured by these sensors: they are returned as 0.
    """
    att = euler_from_quat(orientation)
    eta = np.array([0.0, 0.0, depth, *att])
    eta_dot = np.zeros(6)
    eta_dot[2] = depth_rate
    eta_dot[3:] = Tzyx(att[0], att[1]) @ angular_velocity  # [P eq. 2], angular part
    return eta, eta_dot


@dataclass(frozen=True)
class DepthObserverState:
    """Depth z_hat and depth rate w_hat (NED, m and m/s)."""

    z: float = 0.0
    w: float = 0.0
    initialised: bool = False


def vertical_acceleration(orientation: np.ndarray, specific_force: np.ndarray, gravity: float) -> float:
    """NED vertical acceleration z_ddot = (R f)_z + g from the IMU."""
    from auv_sim.kinematics import rotation_from_quat
    return float(rotation_from_quat(orientation)[2] @ specific_force + gravity)


def depth_observer_step(st: DepthObserverState, depth: float, accel_z: float, dt: float,
                        bandwidth: float) -> DepthObserverState:
    """Pressure-depth + accelerometer complementary observer (critically damped, l1 = 2 w0,
    l2 = w0^2): low-lag depth rate without differentiating the pressure noise."""
    if not st.initialised:
        return DepthObserverState(depth, 0.0, True)
    z = st.z + dt * st.w + 0.5 * dt * dt * accel_z
    w = st.w + dt * accel_z
    r = depth - z
    return DepthObserverState(z + dt * 2.0 * bandwidth * r, w + dt * bandwidth**2 * r, True)
