# The home biped (biped.xml): this project's own 40 kg box-and-capsule robot.
# Schema: schemas/robot.schema.json; what is derived from the model: docs/robots.md.
name: biped
model: {path: ../biped.xml}
base: pelvis
feet: {left: l_foot, right: r_foot}   # soles: the four corner spheres' lowest points
legs:                                 # hip to ankle
  left: [l_hip_yaw, l_hip_roll, l_hip_pitch, l_knee, l_ankle_pitch, l_ankle_roll]
  right: [r_hip_yaw, r_hip_roll, r_hip_pitch, r_knee, r_ankle_pitch, r_ankle_roll]
stance: stand
