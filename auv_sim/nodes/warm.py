"""The simulator's kernels called once on copies while it starts (`auv_control.nodes.kernel_load`)."""
from __future__ import annotations

import numpy as np

from auv_control.nodes.common import ns_to_stamp
from auv_sim.nodes.sim_messages import ground_truth, sensor_messages
from auv_sim.plant.hardware import Hardware
from auv_sim.plant.plant import plant_dynamics, plant_period, specific_force
from auv_sim.plant.sensors import NoiseStream, imu_reading, pressure_reading


def warm_step_kernels(sim, advance: bool = False) -> None:
    """The path of step 0's messages (`SimulatorNode._publish_step`) of simulator ``sim``, or
    with ``advance`` that of a step (`SimulatorNode._advance`), on copies: a hardware chain
    and a noise stream of their own, results discarded, nothing of ``sim`` changed; without
    and with a current."""
    th = sim.nominal.thrusters
    hardware, rng = Hardware(sim.profile, sim.period, th), NoiseStream(0)
    for current in (None, np.zeros(3)):
        tau, x = np.zeros(6), sim.x
        if advance:
            x, _thrust, tau = plant_period(sim.x, np.zeros(th.n), sim.plant, sim.B, sim.plant_thrusters, sim.failed,
                                           hardware.thrust_targets(np.zeros(th.n), 0), np.zeros(6), current,
                                           sim.period, sim.substeps)
        f_sp = specific_force(sim.plant, x, plant_dynamics(0.0, x, sim.plant, tau, current))
        imu = imu_reading(x, f_sp, sim.noise, rng, sim.heading_sd)
        pressure = pressure_reading(x[2], sim.plant.rho, sim.plant.gravity, sim.noise.pressure, rng)
        pressure, imu = hardware.readings(pressure, imu, rng, 0)
        sensor_messages(ns_to_stamp(0), pressure, imu, sim.noise, sim.heading_sd)
        ground_truth(ns_to_stamp(0), x)


def warm_kernels(sim) -> None:
    """Step 0's path and a step's (`warm_step_kernels`): all the simulator's kernels, loaded (or
    compiled) before step 0."""
    warm_step_kernels(sim)
    warm_step_kernels(sim, advance=True)
