"""Controller parameter schema (auv_control.config.schema): the law's gains, axes and limits, the
depth-rate estimator, and the controller node's parameters."""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any, Mapping

from auv_control.config.schema import check_bounds, from_flat, per_key, spec, to_flat
from auv_control.errors import ConfigError

AXES = ('x', 'y', 'z', 'phi', 'theta', 'psi')
CONTROLLER_TYPES = ('iagsta', 'agsta', 'gsta', 'pid')


@dataclass(frozen=True)
class AxisGains:
    """Gains of one axis (units: m or rad for the axis, s)."""

    Lambda: float = spec(1.0, 'Sliding-surface slope Lambda_i [P eq. 15]', lo=1e-3, hi=50.0, units='1/s')
    # 0.2, not 1: the sgn/sqrt terms set the thruster-lag limit cycle (docs/chattering.md)
    mu1: float = spec(0.2, 'GSTA square-root term weight mu_1 [P eq. 12] (> 0)', lo=1e-6, hi=100.0)
    mu2: float = spec(1.0, 'GSTA linear term weight mu_2 [P eq. 12]', lo=0.0, hi=100.0)
    k1_init: float = spec(1.0, 'Initial (GSTA: fixed) gain k1 [P eq. 12]; k_min <= k1_init <= k_max',
                          lo=0.0, hi=1000.0)
    k_min: float = spec(0.2, 'IAGSTA lower gain bound k_min [P eq. 13]', lo=0.0, hi=1000.0)
    k_max: float = spec(50.0, 'Upper clamp on k1 (anti-windup; ours, not the paper); >= k_min',
                        lo=1e-6, hi=1000.0)
    omega: float = spec(2.0, 'Adaptation rate omega [P eq. 13]', lo=0.0, hi=100.0)
    varsigma: float = spec(0.5, 'Adaptation constant varsigma [P eq. 13]', lo=0.0, hi=100.0)
    mu: float = spec(0.01, 'Sliding boundary mu on |sigma| [P eq. 13]', lo=0.0, hi=10.0,
                        units='m/s or rad/s')
    eta_bar: float = spec(0.5, 'k1 rate below k_min, eta_bar [P eq. 13]', lo=0.0, hi=100.0, units='1/s')
    eps: float = spec(0.5, 'epsilon of k2 = 2 eps k1 + beta + 4 eps^2 [P eq. 14] (> 0)', lo=1e-6, hi=100.0)
    beta: float = spec(0.5, 'beta of k2 = 2 eps k1 + beta + 4 eps^2 [P eq. 14] (> 0)', lo=1e-6, hi=1000.0)
    kp: float = spec(60.0, 'PID proportional gain', lo=0.0, hi=1e5, units='N/m or Nm/rad')
    ki: float = spec(5.0, 'PID integral gain', lo=0.0, hi=1e5, units='N/(m s) or Nm/(rad s)')
    kd: float = spec(40.0, 'PID derivative gain', lo=0.0, hi=1e5, units='N s/m or Nm s/rad')
    i_max: float = spec(1.0, 'PID integrator clamp |int e dt|', lo=0.0, hi=1e3, units='m s or rad s')

    def __post_init__(self) -> None:
        check_bounds(self)
        check_rules(self)


#: Cross-field rules of AxisGains (checked after the ranges, on the merged values, so the
#: order of the names in one atomic set never matters). docs/interfaces.md lists them.
GAIN_RULES: tuple[tuple[str, str], ...] = (
    ('k_min <= k_max', 'k_min={k_min!r} exceeds k_max={k_max!r}'),
    ('k_min <= k1_init <= k_max', 'k1_init={k1_init!r} is outside [k_min={k_min!r}, k_max={k_max!r}]'),
)


def check_rules(g: AxisGains) -> None:
    """Raise ConfigError for the first broken cross-field rule of one axis' gains.

    The ranges already give mu >= 0, eps > 0, beta > 0 (so k2 > 0), mu1 > 0, k_max > 0.
    k_min <= k1_init keeps IAGSTA's k1 within [k_min - dt omega sqrt(varsigma/2), k_max]
    from the first step on (below k_min the law only raises k1, at eta_bar).
    """
    if g.k_min > g.k_max:
        raise ConfigError(GAIN_RULES[0][1].format(**vars(g)))
    if not g.k_min <= g.k1_init <= g.k_max:
        raise ConfigError(GAIN_RULES[1][1].format(**vars(g)))


def _default_gains() -> tuple[AxisGains, ...]:
    lin = AxisGains()
    ang = replace(lin, kp=20.0, ki=1.0, kd=8.0)
    return (lin, lin, lin, ang, ang, ang)


@dataclass(frozen=True)
class ControllerParams:
    """Controller selection, controlled axes, per-axis gains and wrench limits."""

    controller_type: str = spec('iagsta', 'Control law: iagsta | agsta | gsta | pid',
                                choices=CONTROLLER_TYPES)
    axes: tuple[str, ...] = spec(('z', 'psi'), 'Controlled axes (subset of x y z phi theta psi)',
                                 read_only=True, choices=AXES)
    wrench_limit: tuple[float, ...] = spec((200.0, 200.0, 200.0, 50.0, 50.0, 50.0),
                                           'Per-axis |tau| clamp of the commanded body wrench',
                                           lo=0.0, hi=1e4, length=6, units='N, Nm')
    gains: tuple[AxisGains, ...] = per_key(_default_gains, AXES)

    def __post_init__(self) -> None:
        check_bounds(self)
        if not self.axes or len(set(self.axes)) != len(self.axes):
            raise ConfigError(f'axes={self.axes!r} must be a non-empty list of distinct axes')
        if len(self.gains) != 6:
            raise ConfigError(f'gains must have one entry per axis {AXES}')

    def axis_mask(self) -> tuple[bool, ...]:
        """True for each controlled axis, in AXES order."""
        return tuple(a in self.axes for a in AXES)


DEPTH_RATE_ESTIMATORS = ('observer', 'levant')


@dataclass(frozen=True)
class EstimatorParams:
    """Depth and depth-rate estimation from the pressure and IMU samples (auv_control.estimation.estimator)."""

    depth_rate: str = spec('observer', 'Depth-rate estimator: observer (pressure + accelerometer) | levant',
                           read_only=True, choices=DEPTH_RATE_ESTIMATORS)
    observer_bandwidth: float = spec(2.0, 'Depth observer bandwidth w0', lo=0.01, hi=20.0, units='rad/s',
                                     read_only=True)
    levant_L: float = spec(5.0, "Levant differentiator bound L on |z'''|", lo=1e-3, hi=1e4, units='m/s^3',
                           read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)


def gain_field_names() -> tuple[str, ...]:
    """Names of the per-axis gain fields."""
    return tuple(f.name for f in fields(AxisGains))


def params_from_flat(flat: Mapping[str, Any], base: ControllerParams | None = None) -> ControllerParams:
    """Merge flat names ('controller_type', 'axes', 'wrench_limit', 'z.k1_init', ...) into params.

    Raises ConfigError naming the parameter when a name is unknown or a value breaks a rule.
    """
    return from_flat(base or ControllerParams(), flat, what='controller')


def params_to_flat(p: ControllerParams) -> dict[str, Any]:
    """Inverse of params_from_flat (for dumps and ROS declarations)."""
    return to_flat(p)


FAILSAFE_MODES = ('zero', 'hold')  # the controller node's failsafe wrench (validation.hold_wrench)


@dataclass(frozen=True)
class SampleLimits:
    """Plausibility bounds of one sensor sample (controller parameters; auv_control.config.schema)."""

    depth_min: float = spec(-2.0, 'Shallowest plausible depth (NED down; negative: above the surface)',
                            lo=-1e4, hi=1e4, units='m', read_only=True)
    depth_max: float = spec(100.0, 'Deepest plausible depth', lo=-1e4, hi=1e4, units='m', read_only=True)
    quat_tolerance: float = spec(0.01, 'Accepted | |q| - 1 | of the IMU quaternion', lo=1e-6, hi=0.5,
                                 read_only=True)
    max_angular_rate: float = spec(20.0, 'Accepted |body rate| per axis', lo=1e-3, hi=1e4, units='rad/s',
                                   read_only=True)
    max_specific_force: float = spec(200.0, 'Accepted |specific force| per axis', lo=1e-3, hi=1e5,
                                     units='m/s^2', read_only=True)

    def __post_init__(self) -> None:
        check_bounds(self)  # finite and within the ranges
        if self.depth_min >= self.depth_max:
            raise ConfigError(f'depth_min={self.depth_min!r} must be < depth_max={self.depth_max!r}')
