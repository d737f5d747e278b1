"""Trajectories, reference windows and the mission part of a scenario.
May import `model`, `config` and `errors`."""
