"""The batch core (many vehicles' closed loops in SIMD lanes) and the headless closed loop on it.
May import `plant`, `disturbance`, `scenario` and auv_control."""
