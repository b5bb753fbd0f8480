"""Scenario runs, benchmarks and figures: the pieces that may import every package."""
