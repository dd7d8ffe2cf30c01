name: panda-wall
description: Panda (7 joints), pose task, pressing a flat surface while tracking a circle, unknown payload.
duration: 5.0
robot:
  example: panda
  ee_frame: panda_hand_tcp
  task: pose
  lock_joints: [panda_finger_joint1, panda_finger_joint2]
initial:
  q: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]
  v: auto
plant:
  dt: 0.0005
  integrator: rk4
  mass_scale: 1.1
  payload: {mass: 0.75, link: panda_hand, xyz: [0.0, 0.0, 0.1]}
trajectory:
  type: cosine
  relative: true
  offset: [-0.04, 0.0, -0.015]
  amplitude: [0.04, 0.04, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]
  orientation: initial
environment:
  type: plane_wall
  normal: [0, 0, 1]
  stiffness: 5000
  damping: 0
  unilateral: true
  location: {type: constant, value: [0, 0, 0], relative: true}
impedance:
  M_m: [4, 4, 4, 0.03, 0.03, 0.03]
  D_m: [150, 150, 150, 1.5, 1.5, 1.5]
  K_m: [900, 900, 900, 12, 12, 12]
metrics: {steady_from: 2.0}
controllers:
  - name: proposed
    type: rtdic
    period: 0.001
    delay: 0.001
    m_bar: &mbar
      - [5.5022, -0.0992, 0.5622, 0.0224, 1.1203, 0.0016]
      - [-0.0992, 2.1513, -0.0188, -0.3673, -0.0226, 0.0002]
      - [0.5622, -0.0188, 2.5381, 0.0338, 0.2255, 0.0]
      - [0.0224, -0.3673, 0.0338, 0.081, 0.0073, -0.0001]
      - [1.1203, -0.0226, 0.2255, 0.0073, 0.2542, -0.0004]
      - [0.0016, 0.0002, 0.0, -0.0001, -0.0004, 0.0033]
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}
    nullspace: &ns {stiffness: 20, damping: [6.5, 11, 9, 9, 2, 2, 0.7], posture: initial}
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: *mbar
    nullspace: *ns
  - name: impedance
    type: impedance
    period: 0.001
    nullspace: *ns
  - name: tdic-no-nullspace
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: *mbar
    nullspace: {stiffness: 0, damping: 0}
