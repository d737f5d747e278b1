# The experiment's seed sets. A seed fixes a plant draw, the sensor noise and the disturbance
# schedule (docs/realism.md), so a seed that tuned the gains must never judge them. The sets
# are disjoint, and auv_sim.experiment.seeds refuses a run whose seeds leave their set or a file
# whose sets overlap. Ranges are inclusive: [first, last].
tuning_train: [5001, 5004]      # the tuner scores candidates on these (docs/tuning.md)
tuning_held_out: [6001, 6016]   # the tuner's winner and the defaults are judged on these
evaluation: [1, 4999]           # the paper job: seed i of a scenario is scenario.seed + i; the bags are i = 0
screening: [7001, 7999]         # the factor screening (docs/screening.md)
