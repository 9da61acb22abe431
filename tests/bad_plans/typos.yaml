# Three mistakes at once, each reported at its own line.
name: typos
control_period: 1e-9
events: [start, done]
constraints:
  - {from: start, to: doen, max: 1.0}
  - {from: start, to: done, mx: 1.0}
