# One activity: move a stable, well damped system from rest at 0 to rest near 0.05.
name: one-activity
description: A single activity on a stable PD system (kp > 0, kd > 0).
control_period: 0.01            # [s]
events: [start, arrived]
systems:
  joint:
    description: A well damped position servo (underdamped, zeta ~ 0.9).
    kp: 25.0                    # [1/s^2]
    kd: 9.0                     # [1/s]
activities:
  - name: reach
    system: joint
    start: start
    finish: arrived
    setpoint_limits: {y: [-0.1, 0.1], ydot: [0.0, 0.0]}
    init: {y: [-0.002, 0.002], ydot: [-0.005, 0.005]}
    goal: {y: [0.04, 0.06], ydot: [-0.02, 0.02]}
constraints:
  - {from: start, to: arrived, min: 0.5, max: 2.0}
