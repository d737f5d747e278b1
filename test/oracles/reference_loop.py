"""Test oracle of the headless loop and the batch core: the closed loop as a plain Python loop,
one step after the other, written apart from the kernel that production runs
(`auv_sim.batch.kernels.run_tile_k`): its own step order, the public core functions (one vehicle
each), scipy's allocation (`alloc_oracle`), the disturbances as the disturbance node gives
them (`auv_sim.nodes.disturbance`: once per control period and held over it, the current
advanced by the schedule's generator from the second period on); the plant profile's stages
from the numpy functions of `realism_oracle`, not the kernels of `auv_sim.plant.realism_kernels`."""
from __future__ import annotations

from typing import Any

import alloc_oracle
import numpy as np
from realism_oracle import (
    command_from_force,
    compensate_deadband,
    delay_line,
    delay_step,
    gyro_bias_step,
    quantise,
    sample_and_hold,
    thrust_from_command,
)

from auv_control.allocation.allocator import Allocator
from auv_control.config.params import ControllerParams, EstimatorParams
from auv_control.control.law import GainTable, control_step, initial_state
from auv_control.control.step import EstimatorState, Sample, controller_step
from auv_control.estimation.estimator import (
    DepthObserverState,
    depth_from_pressure,
    depth_observer_step,
    differentiator_init,
    eta_from_sensors,
    levant_step,
    vertical_acceleration,
)
from auv_control.guidance.trajectory import Reference
from auv_control.model.kinematics import rotation_from_quat
from auv_control.model.vehicle import VehicleParams
from auv_sim.batch.loop import DEFAULT_LOOP, LoopConfig, LoopResult
from auv_sim.plant.plant import NU, Q, eta_of, plant_dynamics, plant_step, specific_force
from auv_sim.plant.plant import initial_state as plant_initial_state
from auv_sim.plant.realism import (
    IDEAL,
    delay_samples,
    draw_plant,
    heading_noise,
    plant_thrusters,
    pressure_latency,
    sensor_noise,
)
from auv_sim.plant.sensors import NoiseStream, imu_reading, pressure_reading
from auv_sim.plant.thrusters import thrust_wrench, thruster_step


def reference_loop(model: VehicleParams, params: ControllerParams, reference: Reference,
             cfg: LoopConfig = DEFAULT_LOOP, plant: VehicleParams | None = None,
             disturbance: Any = None, node_step: bool = False) -> LoopResult:
    """`auv_sim.batch.closed_loop.simulate` written step by step in Python on the public core
    functions (estimation, law, plant, sensors, thrusters) and scipy's allocation. With
    node_step the controller is `auv_control.control.step.controller_step`, as the controller node
    runs it, instead of the estimation and law functions one after the other."""
    prof = cfg.plant_profile
    drawn, base = plant is None, model if plant is None else plant  # parametric changes act on base
    plant = draw_plant(model, prof, cfg.seed) if drawn else plant
    noise = sensor_noise(prof, cfg.noise)
    heading = heading_noise(prof, cfg.noise)
    th = plant.thrusters
    th_lag = plant_thrusters(th, prof)  # the profile's lag (docs/realism.md T5)
    alloc = Allocator(th.positions, th.directions, th.f_min, th.f_max)
    failed = np.zeros(th.n, dtype=bool)
    failed[list(cfg.failed_thrusters)] = True
    plan = alloc.plan(np.flatnonzero(failed))
    rng = NoiseStream(cfg.seed)  # the stream the batch core draws in its kernel
    n_steps = int(round(cfg.duration / cfg.dt))
    h = cfg.dt / cfg.substeps

    out = {k: np.zeros((n_steps, 6)) for k in
           ('eta', 'nu', 'eta_d', 'eta_hat', 'eta_dot_hat', 'sigma', 'k1', 'k2', 'lambda_', 'tau', 'unmet')}
    thrust_cmd_log = np.zeros((n_steps, th.n))
    thrust_log = np.zeros((n_steps, th.n))
    t_log = np.arange(n_steps) * cfg.dt
    period_ns = int(round(cfg.dt * 1e9))  # the simulator node's stamps

    x = plant_initial_state(np.array(cfg.initial_eta))
    thrust = np.zeros(th.n)
    table = GainTable(params)
    cst = initial_state(params)
    dst = differentiator_init()
    obs = DepthObserverState()
    tau_total = np.zeros(6)
    estimator, est = EstimatorParams(depth_rate=cfg.depth_rate, levant_L=cfg.levant_L,
                                     observer_bandwidth=cfg.observer_bandwidth), EstimatorState()
    current = disturbance.current_run() if disturbance is not None else None
    v_c = None                                                             # the current of the last period
    bias = np.zeros(3)                                                     # gyro bias (docs/realism.md S4)
    imu_line = pressure_line = None                                        # latencies S6, S8, from the first sample
    held = 0.0                                                             # the held pressure reading, S7
    n_period = delay_samples(prof.pressure_period, cfg.dt)
    # thruster delay T4
    thrust_line = delay_line(delay_samples(prof.thruster_delay, cfg.dt), np.zeros(th.n))
    for k in range(n_steps):
        t = t_log[k]
        sensed = plant  # the sensors of t see the vehicle as the last period left it (the simulator node)
        if disturbance is not None:  # due in (t_{k-1}, t_k]: in effect from this period's plant on
            for change in disturbance.parametric_due((k - 1) * period_ns / 1e9 if k else -np.inf,
                                                     k * period_ns / 1e9):
                base = base.with_changes(**change)
                plant = draw_plant(base, prof, cfg.seed) if drawn else base
        # sensors at t: specific force from the dynamics of the last period's wrench and current
        f_sp = specific_force(sensed, x, plant_dynamics(t, x, sensed, tau_total, v_c))
        imu = imu_reading(x, f_sp, noise, rng, heading)
        pressure = pressure_reading(x[2], sensed.rho, sensed.gravity, noise.pressure, rng)
        if prof != IDEAL:
            z_bias = rng.standard_normal(3) if prof.gyro_bias_walk > 0 else np.zeros(3)
            held = sample_and_hold(held, float(quantise(pressure, prof.pressure_step)), k, n_period)
            sample = np.concatenate([imu.orientation, imu.angular_velocity + bias, imu.linear_acceleration])
            bias = gyro_bias_step(bias, prof.gyro_bias_walk, cfg.dt, z_bias)
            if imu_line is None:
                imu_line = delay_line(delay_samples(prof.sensor_delay, cfg.dt), sample)
                pressure_line = delay_line(delay_samples(pressure_latency(prof), cfg.dt), np.array([held]))
            sample, imu_line = delay_step(imu_line, sample)
            p_out, pressure_line = delay_step(pressure_line, np.array([held]))
            pressure = float(p_out[0])
            imu = type(imu)(sample[0:4], sample[4:7], sample[7:10])
        depth = depth_from_pressure(pressure, model.rho, model.gravity)
        ref = reference.sample(t)
        if node_step:
            sample = Sample(depth, imu.orientation, imu.angular_velocity, imu.linear_acceleration)
            step = controller_step(table, model, estimator, est, cst, ref, sample, cfg.dt)
            est, tau, cst_next, inner = step.estimator, step.tau, step.state, step.internals
            eta_hat, eta_dot_hat = step.eta, step.eta_dot
        else:
            if cfg.depth_rate == 'levant':
                dst = levant_step(dst, depth, cfg.dt, cfg.levant_L)
                z_hat, w_hat = dst.z[0], dst.z[1]
            else:
                a_z = vertical_acceleration(imu.orientation, imu.linear_acceleration, model.gravity)
                obs = depth_observer_step(obs, depth, a_z, cfg.dt, cfg.observer_bandwidth)
                z_hat, w_hat = obs.z, obs.w
            eta_hat, eta_dot_hat = eta_from_sensors(z_hat, w_hat, imu.orientation, imu.angular_velocity)
            tau, cst_next, inner = control_step(table, model, ref, eta_hat, eta_dot_hat, cst, cfg.dt)
        u = alloc_oracle.thrust(plan, tau)
        # log
        out['eta'][k] = eta_of(x)
        out['nu'][k] = x[NU]
        out['eta_d'][k] = ref[0]
        out['eta_hat'][k] = eta_hat
        out['eta_dot_hat'][k] = eta_dot_hat
        out['sigma'][k] = inner.sigma
        out['k1'][k] = inner.k1
        out['k2'][k] = inner.k2
        out['lambda_'][k] = inner.lambda_
        out['tau'][k] = tau
        out['unmet'][k] = tau - alloc.B @ u
        thrust_cmd_log[k] = u
        thrust_log[k] = thrust
        cst = cst_next
        target = u
        if prof != IDEAL:  # docs/realism.md T1-T4, T6
            u_esc = command_from_force(u, th.f_min, th.f_max)
            if prof.deadband_compensation:
                u_esc = compensate_deadband(u_esc, prof.deadband)
            esc, thrust_line = delay_step(thrust_line, quantise(u_esc, prof.esc_step))
            target = thrust_from_command(esc, th.f_max, th.f_min, prof.deadband, prof.curve_exponent)
        # plant over [t, t + dt], the disturbance node's wrench and current of t held over it
        w = None
        if disturbance is not None:
            w = disturbance.wrench(t, rotation_from_quat(x[Q]), x[2])
            v_c = np.zeros(3) if current is None else current.velocity if k == 0 else current.advance(cfg.dt)
        for _ in range(cfg.substeps):
            thrust = thruster_step(thrust, target, th_lag, h, failed)
            tau_total = thrust_wrench(alloc.B, thrust)
            if w is not None:
                tau_total = tau_total + w
            x = plant_step(x, plant, tau_total, h, v_c)
    return LoopResult(t=t_log, thrust_cmd=thrust_cmd_log, thrust=thrust_log, **out)
