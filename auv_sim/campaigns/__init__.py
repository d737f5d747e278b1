"""Campaign files, their tasks, the local and Ray runners and the result store.
May import `batch`, `scenario`, `plant`, `disturbance` and auv_control."""
