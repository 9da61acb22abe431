"""Flow tubes: from a goal polygon to the durations the dynamics can achieve.

The modules, in pipeline order: :mod:`.polygon` (convex polygons of the phase plane),
:mod:`.cross_sections` (the cross sections ``CS(d)`` of one tube), :mod:`.controllability`
(Theorem 1 and the fan-out tubes of one chain of activities), :mod:`.section_cache`
(tubes reused by exact translation) and :mod:`.tubes` (every chain of a plan, iterated
with the temporal network until nothing changes).
"""
