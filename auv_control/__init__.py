"""auv_control: ROS-free IAGSTA controller, baselines, allocation, estimation, analysis."""

__version__ = '0.1.0'
