"""Post-run analysis: paper metrics and figures (ROS-free)."""
