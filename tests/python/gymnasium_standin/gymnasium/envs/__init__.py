"""gymnasium.envs (stand-in)."""
