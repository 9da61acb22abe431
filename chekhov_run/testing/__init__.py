"""Test and benchmark instrumentation for the biped: tracking measurements, scenarios.

The runtime never imports this package (``tests/test_layers.py``).
"""
