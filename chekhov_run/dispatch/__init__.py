"""The dispatch loop and what it keeps.

Running activities, targets, contingent windows, records and reports, the dispatcher's
configuration, state jumps.
"""
