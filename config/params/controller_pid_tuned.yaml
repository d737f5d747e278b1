# PID with tuned gains (issue 14.2; docs/tuning.md). Use after controller.yaml:
#   --params-file config/params/controller.yaml --params-file config/params/controller_pid_tuned.yaml
# objective: J = rmse_z / 1 cm + rmse_psi / 1 deg + 0.25 (mean|tau_z| / 10 N + mean|tau_psi| / 1 N m) + chatter_z / 2 N + chatter_psi / 0.2 N m (chatter: rms of tau above 1 Hz), mean over the cases
# plant profile pool; scenarios nominal, parametric, pushes; 60 s per training case, 60 s per held-out case
# training seeds: 1-4; held-out seeds: 1001-1016
# budget (the same for every law): 64 Sobol candidates (the defaults first) + 2 local rounds x 32 = 128 candidates, each on 12 training cases (scramble/step seed 14)
# J training: default 6.815 -> tuned 2.391; held-out: default 6.984 -> tuned 2.413
# reproduce: python -m auv_sim.cli.tune --out out/tune --write-params
/**/controller:
  ros__parameters:
    controller_type: pid  # the law this file selects
    z:
      kp: 508.1  # tuned (default 60.0), searched on [1, 1000]
      ki: 200.0  # tuned (default 5.0), searched on [0.1, 200]
      kd: 88.73  # tuned (default 40.0), searched on [1, 500]
    psi:
      kp: 46.67  # tuned (default 20.0), searched on [0.5, 300]
      ki: 0.4978  # tuned (default 1.0), searched on [0.05, 50]
      kd: 8.047  # tuned (default 8.0), searched on [0.2, 100]
