# Heron: a test biped written only as a description (tests/robots/heron/heron.xml, this
# project's own, MIT). Only the issue's keys: everything else is derived from the model.
name: heron
model: {path: heron.xml}
base: pelvis
feet: {left: left_sole_frame, right: right_sole_frame}
legs:                                 # hip to ankle: roll, yaw, pitch, knee, ankle pitch, roll
  left: [left_hip_roll, left_hip_yaw, left_hip_pitch, left_knee, left_ankle_pitch, left_ankle_roll]
  right: [right_hip_roll, right_hip_yaw, right_hip_pitch, right_knee, right_ankle_pitch, right_ankle_roll]
stance: ready
