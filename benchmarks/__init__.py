"""Benchmarks of Chekhov (not tests): run with ``make bench``."""
