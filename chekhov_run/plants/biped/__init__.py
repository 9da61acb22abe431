"""The MuJoCo biped: plant, model, whole-body QP, supports, recovery, ball scene, render.

Also the mass estimate and model errors. Importing this package imports nothing; its
modules import MuJoCo, and :mod:`chekhov_run.plants` does not.
"""
