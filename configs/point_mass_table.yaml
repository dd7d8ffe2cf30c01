# A point mass (robots/cartesian3: three prismatic joints, 2 kg, no rotation) pressing the table
# top of configs/panda_table.yaml and drawing the same circle (issue 23): the minimal plant for
# contact, no arm coupling. The same impedance per axis; the same tool sphere, table, friction
# mu = 0.5 and MuJoCo contact parameters.
#  * environment.friction_model: coulomb (default): MuJoCo's contact is frictionless and rtdic
#    applies Coulomb's law at the centre of pressure with the normal force of MuJoCo's last
#    forward pass; --set environment.friction_model=mujoco runs MuJoCo's own friction cone,
#    which lifts a sliding tool (README, "Real contact": the contact hops, in contact 88-91 %).
#  * the target impedance predicts F_n = K_m K_e/(K_m + K_e) * 0.015 m; MuJoCo's soft contact
#    has no stiffness in N/m: the frictionless run measures F_n = 13.26 N.
name: point-mass-table
description: A 2 kg point mass (3 prismatic joints) pressing a table top (MuJoCo contact, friction 0.5) while tracking a circle.
duration: 3.0                     # [s]
robot:
  urdf: ../robots/cartesian3/cartesian3.urdf
  ee_frame: tool
  task: position
initial:
  q: [0.0, 0.0, 0.0]
  v: auto
plant:
  dt: 0.0005
  integrator: mujoco_implicitfast
  engine: mujoco
trajectory:
  type: cosine
  relative: true
  offset: [-0.04, 0.0, -0.015]
  amplitude: [0.04, 0.04, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]
environment:
  type: scene
  bodies:
    - {name: table, shape: box, size: [0.3, 0.3, 0.02], position: [0.0, 0.0, -0.03]}
  tool: {shape: sphere, radius: 0.01}
  friction: 0.5
  solref: [0.02, 1.0]
impedance:
  M_m: [4, 4, 4]
  D_m: [150, 150, 150]
  K_m: [900, 900, 900]
metrics: {steady_from: 1.0}
controllers:
  - name: proposed
    type: rtdic
    period: 0.001
    delay: 0.001
    m_bar: auto
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03, discretization: implicit}
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: auto
  - name: impedance
    type: impedance
    period: 0.001
