"""The paper's experiment: seed sets, Monte Carlo, tuning, factor screening and their tables.
May import `campaigns`, `batch`, `scenario`, `plant`, `disturbance` and auv_control."""
