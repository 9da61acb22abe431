name: broken
events: [start, done
constraints:
  - {from: start, to: done, max: 1.0}
