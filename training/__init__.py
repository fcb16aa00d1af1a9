"""Training runners and recipes on rsl_rl."""
