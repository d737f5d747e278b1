# Monte Carlo campaign (docs: README "Campaigns"). Every combination of controller x gain
# point x scenario x seed x perturbation draw is one case, i.e. one row of the output CSV.
name: example
duration: 10.0                  # s, overrides the scenarios' durations
scenarios: [nominal]
seeds: [1, 2]                   # sensor-noise / disturbance seeds
controllers:
  iagsta:
    grid: {z.omega: [0.5, 1.0], z.k1_init: [1.0, 2.0]}   # gain grid (cartesian product)
  pid: {}                                                  # defaults only
perturbations:
  draws: 2                      # random plants per (seed, scenario)
  added_mass: 0.2               # +-20 % (uniform) on the plant's added mass
  damping: 0.2                  # +-20 % on the plant's damping (all axes)
  buoyancy_offset: 2.0          # +-2 N buoyancy offset
objective: {metric: rmse_z, mode: min}   # best gains: lowest mean over the cases of a gain point
