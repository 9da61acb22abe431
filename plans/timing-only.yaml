# Timing only: events and temporal constraints, no activities. It compiles to a
# dispatchable temporal network alone.
name: timing-only
description: Three events; a rigid pair and a flexible window.
events: [start, ready, go, done]
constraints:
  - {from: start, to: ready, min: 0.2, max: 0.5}   # [s]
  - {from: ready, to: go, min: 0.3, max: 0.3}      # rigid: exactly 0.3 s
  - {from: start, to: done, max: 2.0}              # min defaults to 0
  - {from: go, to: done, min: 0.1}                 # max defaults to .inf
