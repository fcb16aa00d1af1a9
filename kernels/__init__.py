"""Warp kernels: per-env math of ConsJump (actuators, contacts, observations, rewards, gate geometry, resets)."""
