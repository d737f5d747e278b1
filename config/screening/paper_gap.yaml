# Factor screening of the IAGSTA-AGSTA comparison (docs/screening.md): which departures of the
# plant and of the gains from the pool profile move the paper's effects, and where in that
# space the paper's effect sizes appear. Read by auv_sim.experiment.screen_design (checked before any
# case runs: a factor naming a field the plant profile or the case does not have is refused).
name: paper_gap
base_profile: pool            # every design point is this profile with the factors' values (docs/realism.md)
scenarios: [nominal, parametric]
laws: [iagsta, agsta]         # [compared, baseline]: effects are iagsta relative to agsta
duration: 60.0                # s per run: the paper's runs are about 60 s (Figs 2 and 6)
seeds: 8                      # K: both laws on the same K seeds of the set below, per point and scenario
seed_set: screening           # config/experiment/seeds.yaml
trajectories: 10              # R: Morris trajectories; R (k + 1) design points
num_levels: 4                 # Morris grid levels p (step 2/3 of each range)
design_seed: 7                # SALib's sample seed
# effect per point and metric claim: the Hodges-Lehmann shift of iagsta - agsta over the seeds,
# relative to agsta's median (the paper job's effect, auv_sim.experiment.paper_mc._metric_evidence)
effect: hodges_lehmann_relative
# a point shows "the paper's size" when its effect reaches this share of the paper's
# (Tables I and IV: same sign, at least half as large; gain claims: a share of seeds >= 0.5)
paper_fraction: 0.5
gains: tuned                  # gain set when no factor sets it
# Factors: name (a PlantProfile field for target profile, a case field for target case, gains),
# range + distribution (uniform | log) or levels, unit, source of the range. One line each.
factors:
  - {name: pressure_noise, target: profile, range: [5.0, 60.0], distribution: uniform, unit: Pa, source: "MS5837-30BA 0.2 mbar RMS at OSR 8192 (realism S2) down to 0.05 mbar averaged, up to 0.6 mbar at low OSR or with thruster wash on the port (assumption)"}
  - {name: pressure_period, target: profile, range: [0.01, 0.06], distribution: uniform, unit: s, source: "a new depth every control step (100 Hz) up to ms5837-python's 41 ms at OSR 8192 (S7) and a slower serial link (60 ms, assumption)"}
  - {name: pressure_latency, target: profile, range: [0.0, 0.06], distribution: uniform, unit: s, source: "none up to ms5837-python's 33 ms (S8) plus a 25 ms link (assumption)"}
  - {name: heading_noise, target: profile, range: [0.002, 0.035], distribution: log, unit: rad, source: "0.1 deg (a gyro-stabilised AHRS far from steel) to 2 deg (a magnetometer heading in a tank near steel); pool 1.0 deg, NAV440 datasheet (S5)"}
  - {name: thruster_lag, target: profile, range: [0.03, 0.3], distribution: log, unit: s, source: "pool 0.1 s (T5, the preset's estimate); a small ROV thruster spins up in tens of ms unloaded and a few hundred ms near hover (assumption)"}
  - {name: thruster_delay, target: profile, range: [0.0, 0.1], distribution: uniform, unit: s, source: "30 ms at 100 Hz PWM (T4, Blue Robotics); a user measured 110 ms including the deadband"}
  - {name: deadband, target: profile, range: [0.0, 0.15], distribution: uniform, unit: '-', source: "pool 0.075 = 30 us of 400 us (T1); 0 is an ideal ESC, 60 us a badly calibrated one"}
  - {name: deadband_compensation, target: profile, levels: [false, true], unit: '', source: "pool false: ArduSub's linear map (T6); true: a driver that shifts a non-zero command past the deadband"}
  - {name: buoyancy_offset, target: case, range: [-3.0, 10.0], distribution: uniform, unit: N, source: "trim error +-2 N (H4) up to +10 N, the size of the paper's floats; parametric adds its +8 N on top"}
  - {name: damping_scale, target: case, range: [0.5, 2.0], distribution: log, unit: '-', source: "a shift of the centre of pool's per-seed log-uniform draw in [1/8, 8] (H2): half to twice the preset's damping"}
  - {name: gains, target: gains, levels: [tuned, defaults], unit: '', source: "each law's tune (controller_<law>_tuned.yaml, docs/tuning.md) against the shared defaults of controller.yaml, the stand-in for the paper's gains, which it does not publish"}
