"""Pushes, currents, waves and the scheduled parametric changes of the plant.
May import `plant` and auv_control's public names."""
