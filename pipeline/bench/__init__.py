"""Benchmarks behind ``python -m pipeline bench``; each prints a JSON line last."""
