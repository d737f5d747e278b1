"""Parameter dataclasses, the one parameter schema, the nodes' parameter tables, config paths.
May import `errors` only."""
