"""Commands: each module has a `run(cfg)` taking its structured config (tests call these)."""
