"""Viser web viewer for rollouts."""
