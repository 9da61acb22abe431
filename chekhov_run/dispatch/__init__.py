"""The dispatch loop and what it keeps.

The loop (dispatcher), its two executor strategies (adaptive: the flow-tube dispatcher;
fixed: the fixed-schedule baseline), the run's state and the plan's tables (state), the
plant by plan system (channels), targets, the intake of the world's events, contingent
windows, running activities, records and reports, the configuration, state jumps.
"""
