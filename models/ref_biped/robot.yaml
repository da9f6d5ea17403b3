# Stride reference biped: what the URDF lacks (see docs/model-format.md).
name: ref_biped
urdf: robot.urdf

legs:
  left:
    hip_yaw: l_hip_yaw
    hip_roll: l_hip_roll
    hip_pitch: l_hip_pitch
    knee: l_knee
    ankle_pitch: l_ankle_pitch
    ankle_roll: l_ankle_roll
  right:
    hip_yaw: r_hip_yaw
    hip_roll: r_hip_roll
    hip_pitch: r_hip_pitch
    knee: r_knee
    ankle_pitch: r_ankle_pitch
    ankle_roll: r_ankle_roll

feet:        # sole rectangle in the foot link's frame (the ankle-roll child)
  left: {center: [0.01, 0.0, -0.033], length: 0.10, width: 0.055}
  right: {center: [0.01, 0.0, -0.033], length: 0.10, width: 0.055}

waist: {yaw: waist_yaw, roll: waist_roll, pitch: waist_pitch}
torso: torso  # link that carries loads and wind

arms:
  left: [l_shoulder_pitch, l_shoulder_roll, l_elbow]
  right: [r_shoulder_pitch, r_shoulder_roll, r_elbow]

servos:      # per joint: bus ID, model, zero offset (rad) and direction (servo = direction * q + offset)
  l_hip_yaw: {id: 1, model: xm430-w350, offset: 0.0, direction: 1}
  l_hip_roll: {id: 2, model: xm430-w350, offset: 0.0, direction: 1}
  l_hip_pitch: {id: 3, model: xm430-w350, offset: 0.0, direction: 1}
  l_knee: {id: 4, model: xm540-w270, offset: 0.0, direction: 1}
  l_ankle_pitch: {id: 5, model: xm430-w350, offset: 0.0, direction: 1}
  l_ankle_roll: {id: 6, model: xm430-w350, offset: 0.0, direction: 1}
  r_hip_yaw: {id: 7, model: xm430-w350, offset: 0.0, direction: 1}
  r_hip_roll: {id: 8, model: xm430-w350, offset: 0.0, direction: 1}
  r_hip_pitch: {id: 9, model: xm430-w350, offset: 0.0, direction: 1}
  r_knee: {id: 10, model: xm540-w270, offset: 0.0, direction: 1}
  r_ankle_pitch: {id: 11, model: xm430-w350, offset: 0.0, direction: 1}
  r_ankle_roll: {id: 12, model: xm430-w350, offset: 0.0, direction: 1}
  waist_yaw: {id: 13, model: xm430-w350, offset: 0.0, direction: 1}
  waist_roll: {id: 14, model: xm430-w350, offset: 0.0, direction: 1}
  waist_pitch: {id: 15, model: xm430-w350, offset: 0.0, direction: 1}
  l_shoulder_pitch: {id: 16, model: xl430-w250, offset: 0.0, direction: 1}
  l_shoulder_roll: {id: 17, model: xl430-w250, offset: 0.0, direction: 1}
  l_elbow: {id: 18, model: xl430-w250, offset: 0.0, direction: 1}
  r_shoulder_pitch: {id: 19, model: xl430-w250, offset: 0.0, direction: 1}
  r_shoulder_roll: {id: 20, model: xl430-w250, offset: 0.0, direction: 1}
  r_elbow: {id: 21, model: xl430-w250, offset: 0.0, direction: 1}

strength:
  voltage: 12.0     # supply, V: stall torque and no-load speed scale with it
  derating: 0.5     # continuous-duty share of stall torque the servos may be asked for

poses:       # rad; joints not listed are 0
  rest: {l_hip_pitch: -1.2, l_knee: 2.3, l_ankle_pitch: -1.1, r_hip_pitch: -1.2, r_knee: 2.3, r_ankle_pitch: -1.1,
         l_shoulder_roll: 0.15, r_shoulder_roll: -0.15, l_elbow: -0.5, r_elbow: -0.5}

gait:        # defaults; omitted ones are scaled from the leg length
  control_rate_hz: 200
  step_length: 0.05
  step_width: 0.07
  step_duration: 0.5
  double_support: 0.2
  foot_clearance: 0.025
  pelvis_height: 0.285
  max_step_length: 0.08
  max_step_turn: 0.35
