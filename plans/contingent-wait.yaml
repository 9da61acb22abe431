# A contingent event: the world, not the executive, decides when the ball arrives, between
# 1 and 2 s after its launch. The foot must start at most 0.7 s before the ball arrives and
# at most 0.4 s after it. Starting early bets on an early ball; so the compiled plan
# waits: foot_start waits until launch + 1.3 s unless ball_arrives has happened (Hunsberger
# 2009's example in seconds). Events and constraints only, no activities.
name: contingent-wait
description: A ball that arrives when the world decides, and a foot that waits for it.
events: [start, launch, ball_arrives, foot_start]
constraints:
  - {from: start, to: launch, min: 0.5, max: 0.5}                          # [s]
  - {from: launch, to: ball_arrives, min: 1.0, max: 2.0, contingent: true} # the world picks
  - {from: launch, to: foot_start, min: 0}                                 # not before the launch
  - {from: foot_start, to: ball_arrives, min: -0.4, max: 0.7}              # ball 0.4 s before to 0.7 s after
