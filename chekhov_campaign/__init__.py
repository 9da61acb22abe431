"""Seeded robustness campaigns: the dispatcher against baselines under random state jumps.

A campaign (``docs/robustness.md``) runs ``runs`` seeded *trials* of one plan on the ideal
plant. Trial ``i`` draws, from ``SeedSequence([seed, i])``: a start state inside the init
regions (:func:`~chekhov_run.dispatch.dispatcher.initial_states`), a CM system (``cm_*``), a sign
and a jump time uniform over the undisturbed greedy run of the dispatcher (the shortest
run of the executors, so that every one of them still runs when the jump hits). Each
magnitude bin applies one state jump of that magnitude (velocity [m/s] or position [m])
with the trial's system, sign and time, so the bins differ only in the magnitude (a
paired design). Every executor meets exactly the same disturbances:

- ``retiming``: our dispatcher (re-timing on, greedy firing, ``on_exit`` QP).
- ``retiming_target``: the same, firing each event not before its target
  (``PRESETS["target"]``, ``qcp-run run --fire target``): the handover rule of the
  fixed schedule, so that the comparison with it isolates the temporal flexibility.
- ``no_retiming``: the paper's dispatcher (``PRESETS["paper"]``, ``retime=False``):
  aborts when a state leaves its tube.
- ``fixed``: a fixed-schedule executor (:func:`run_fixed_schedule`): each event at the
  time the dispatcher fired it in the trial's *undisturbed* run with target firing
  (at its initialisation target, the largest-margin time), each fan-out on the tube that
  run ended in; setpoints from the tube's QP for the fixed remaining time; no re-timing,
  no monitoring, no abort.

Every run is judged by one checker (:func:`judge`) from what happened, not from what the
executor says: each fired event against the plan's temporal network (the distance
matrix) and each finished activity's end state against its goal region. A run is a
``success`` (all events fired, nothing violated), a ``clean abort`` (aborted, nothing
violated before the abort) or a ``silent failure`` (a goal or window violated before any
abort was raised, or without one).

The three campaigns (the ideal plant's state jumps, the biped's pushes, the kick with the
real ball) are instances of one :class:`~.campaign.Campaign` (its spec, the hash naming it,
the table of its runs, its summary), run into a folder by one store
(:func:`~.store.run_stored_campaign`: ``runs.h5``, resumed) on one backend switch
(:func:`~.backends.open_backend`: local processes or Dask). Modules, from the bottom:

- the draws and runs: :mod:`.trials`, :mod:`.judge`, :mod:`.oracle`, :mod:`.fixed`
  (the fixed-schedule executor), :mod:`.executors`, :mod:`.runner` (the ideal plant's
  trials, tables and :func:`run_campaign` in memory); :mod:`.biped` (pushes and model
  errors on the biped: draws, executors, outcomes with the fall, :class:`~.biped.BipedSpec`);
  :mod:`.kick` (the ball's arrival inside and outside its window, :class:`~.kick.KickSpec`);
- the summaries: :mod:`.biped_summary` (rates per bin, the 50 % impulse per heading, the
  capture-point bound, ``success.png``), :mod:`.kick_summary` (``kick_campaign.png``);
- the framework: :mod:`.table` (the HDF5 table), :mod:`.campaign` (the protocol and the
  hash rule), :mod:`.backends` (local processes, and :mod:`.dask_`, the only module that
  imports dask: ``pip install 'chekhov[campaign]'``), :mod:`.store` (into a folder, resumed);
- the instances: :mod:`.ideal`, :mod:`.biped_campaign`, :mod:`.kick_campaign`;
- :mod:`.cli`: ``qcp-run campaign``, registered through the entry-point group
  ``chekhov_run.commands``. The runtime never imports this package.
"""

from __future__ import annotations

from chekhov_campaign.executors import EXECUTORS, Executor, run_executor
from chekhov_campaign.fixed import FixedSchedule, fixed_schedule, run_fixed_schedule
from chekhov_campaign.judge import OUTCOMES, Outcome, judge, outcome_of_report
from chekhov_campaign.runner import (
    CampaignResult,
    Rates,
    RunResult,
    run_campaign,
    run_event_jumps,
    wilson_interval,
)
from chekhov_campaign.trials import Kind, Trial, trials

__all__ = [
    "EXECUTORS",
    "OUTCOMES",
    "CampaignResult",
    "Executor",
    "FixedSchedule",
    "Kind",
    "Outcome",
    "Rates",
    "RunResult",
    "Trial",
    "fixed_schedule",
    "judge",
    "outcome_of_report",
    "run_campaign",
    "run_event_jumps",
    "run_executor",
    "run_fixed_schedule",
    "trials",
    "wilson_interval",
]
