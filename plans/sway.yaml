# Sway: shift the centre of mass to the left and back, within time windows.
name: sway                      # plan name
control_period: 0.01            # [s] dispatcher tick; cross sections at every multiple
events: [start, shifted, finish]
systems:                        # SISO: y'' = kp (y_set - y) + kd (yd_set - y')
  cm_y: {kp: 20.0, kd: 9.0}
activities:
  - name: shift_left
    system: cm_y
    start: start
    finish: shifted
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    init: {y: [-0.005, 0.005], ydot: [-0.01, 0.01]}          # a box ...
    goal: {vertices: [[0.06, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05]]}  # ... or a polygon
    next: shift_back            # optional successor on the same system
  - name: shift_back
    system: cm_y
    start: shifted
    finish: finish
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}
constraints:
  - {from: start, to: shifted, min: 0.5, max: 1.2}
  - {from: start, to: finish, min: 1.5, max: 3.0}
