"""auv_sim: ROS-free vehicle model, plant integration, sensors, references, disturbances."""
