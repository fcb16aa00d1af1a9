"""Environments: the batched Newton simulation core and the rsl_rl VecEnv tasks on top of it."""
