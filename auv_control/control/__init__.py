"""The laws (IAGSTA, AGSTA, GSTA, PID), their gain tables and the controller step.
May import `model`, `estimation`, `config`, `errors` and `runtime.jit`."""
