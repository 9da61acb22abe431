# The Booster T1 from MuJoCo Menagerie (Apache-2.0), as published: 23 joints, position
# servos in the file, replaced at load time by torque motors limited by actuatorfrcrange.
# Schema: schemas/robot.schema.json; what is derived from the model: docs/robots.md.
name: booster_t1
model: {menagerie: booster_t1, file: t1.xml}
base: Trunk
feet: {left: left_foot_link, right: right_foot_link}   # soles: the foot boxes' bottom faces
legs:                                                  # hip to ankle
  left: [Left_Hip_Pitch, Left_Hip_Roll, Left_Hip_Yaw, Left_Knee_Pitch, Left_Ankle_Pitch, Left_Ankle_Roll]
  right: [Right_Hip_Pitch, Right_Hip_Roll, Right_Hip_Yaw, Right_Knee_Pitch, Right_Ankle_Pitch, Right_Ankle_Roll]
stance: home
