name: ur5-wall
description: UR5, pose task, pressing a flat surface while tracking a circle on it, unknown payload.
duration: 5.0
robot:
  example: ur5
  ee_frame: tool0
  task: pose
initial:
  q: [0.0, -1.2, 1.6, -1.97, -1.57, 0.0]
  v: auto
plant:
  dt: 0.0005
  integrator: rk4
  mass_scale: 1.1
  payload: {mass: 1.0, link: wrist_3_link, xyz: [0.0, 0.12, 0.0]}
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
  M_m: [4, 4, 4, 0.1, 0.1, 0.1]
  D_m: [150, 150, 150, 5, 5, 5]
  K_m: [900, 900, 900, 40, 40, 40]
metrics: {steady_from: 2.0}
controllers:
  - name: proposed
    type: rtdic
    period: 0.001
    delay: 0.001
    m_bar: [1.5, 1.5, 1.5, 0.008, 0.008, 0.008]
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: [1.5, 1.5, 1.5, 0.008, 0.008, 0.008]
  - name: impedance
    type: impedance
    period: 0.001
