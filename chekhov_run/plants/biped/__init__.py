"""The MuJoCo biped: plant, model, whole-body QP, supports, recovery, ball scene, render.

The plant (:mod:`.plant`) is built of its footing (the support state machine), its
perception (sensing with the model error's delay and noise), its pushes, the ZMP limit
(:mod:`.support`) and the whole-body QP (:mod:`.wbc`); also the mass estimate and model
errors. Importing this package imports nothing; its modules import MuJoCo, and
:mod:`chekhov_run.plants` does not.
"""
