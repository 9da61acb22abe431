"""Chekhov compiler: qualitative state plans (YAML) into qualitative control plans (HDF5)."""
