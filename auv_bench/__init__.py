"""Benchmark protocol: adaptive controllers against RL agents on the AUV attitude task."""
