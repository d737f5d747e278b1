"""The simulated vehicle: its integration, sensors, thrusters and realism profiles.
May import auv_control's public names only."""
