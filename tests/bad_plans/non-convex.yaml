# The goal polygon has a dent: its third vertex lies inside the others.
name: dented
events: [start, done]
systems:
  x: {kp: 4.0, kd: 4.0}
activities:
  - name: move
    system: x
    start: start
    finish: done
    setpoint_limits: {y: [-1.0, 1.0], ydot: [0.0, 0.0]}
    goal:
      vertices: [[0.0, -0.1], [0.2, -0.1], [0.1, 0.0], [0.2, 0.1], [0.0, 0.1]]
constraints:
  - {from: start, to: done, min: 1.0, max: 2.0}
