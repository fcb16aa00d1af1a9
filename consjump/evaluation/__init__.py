"""Evaluation of trained policies in simulation: seeded gate-traversal suites with JSON reports and PNG plots."""
