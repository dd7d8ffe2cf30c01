# Franka Panda pressing a real table top (MuJoCo's geometric contact, issue 15) while drawing
# the circle of configs/panda_wall.yaml: the same robot, posture, payload, reference,
# impedance and controllers; the plane wall's spring is replaced by a rigid box (the table top)
# and a sphere of radius 1 cm centred on the TCP (the tool), with Coulomb friction mu = 0.5.
# Frictionless variant: rtdic run configs/panda_table.yaml --set environment.friction=0
#
#  * plant.engine: mujoco (pip install "rtdic[mujoco]"): MuJoCo's dynamics and contact, its C
#    functions called from the compiled loop, MuJoCo's own implicitfast integrator at
#    dt = 0.5 ms (MuJoCo steps, one forward pass per step; rtdic's RK4 over MuJoCo's passes:
#    --set plant.integrator=rk4, the same figures to 0.1 N, half the speed), torque held per
#    period.
#  * the table's top face is at the tool sphere's lowest point at q0 (the box's centre 1 cm +
#    2 cm below the TCP); the reference goes 1.5 cm below the start, so 1.5 cm into the table.
#  * contact: MuJoCo's default solref (0.02 s, damping ratio 1) and solimp; MuJoCo's soft
#    contact has no stiffness in N/m (it scales with the effective mass): the README states the
#    one measured (normal force / penetration). Against a rigid surface the target impedance
#    predicts F_n = K_m * 0.015 m = 13.5 N (the plane wall of 5000 N/m: 11.44 N).
#  * F_e: the contact wrench on the tool from MuJoCo (force and its moment about the TCP, world
#    axes), read at each sample under the torque held over the previous period.
name: panda-table
description: Panda (7 joints), pose task, pressing a table top (MuJoCo contact, friction 0.5) while tracking a circle, unknown payload.
duration: 5.0                     # [s]
robot:
  example: panda
  ee_frame: panda_hand_tcp
  task: pose
  lock_joints: [panda_finger_joint1, panda_finger_joint2]
initial:
  q: [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398]   # q_neutral (SRDF)
  v: auto
plant:
  dt: 0.0005
  integrator: mujoco_implicitfast
  engine: mujoco
  mass_scale: 1.1                 # every link 10 % heavier than the controllers' model
  payload: {mass: 0.75, link: panda_hand, xyz: [0.0, 0.0, 0.1]}   # at the TCP
trajectory:
  type: cosine
  relative: true
  offset: [-0.04, 0.0, -0.015]
  amplitude: [0.04, 0.04, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]
  orientation: initial            # hold the tool-down orientation of q0
environment:
  type: scene
  bodies:
    - {name: table, shape: box, size: [0.3, 0.3, 0.02], position: [0.0, 0.0, -0.03]}
  tool: {shape: sphere, radius: 0.01}
  friction: 0.5                   # Coulomb mu (0: frictionless)
  solref: [0.02, 1.0]             # MuJoCo's default (time constant [s], damping ratio)
impedance:                        # per axis [x, y, z, rx, ry, rz]
  M_m: [4, 4, 4, 0.03, 0.03, 0.03]
  D_m: [150, 150, 150, 1.5, 1.5, 1.5]
  K_m: [900, 900, 900, 12, 12, 12]
metrics: {steady_from: 2.0}
controllers:
  - name: proposed
    type: rtdic
    period: 0.001
    delay: 0.001
    m_bar: auto                   # 0.5 M_x(q0) of the nominal model, resolved at load
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03,
          discretization: implicit}   # Table I gains, implicit; auto gives these (lag 3-4 ms)
    nullspace: &ns {stiffness: 20, damping: [6.5, 11, 9, 9, 2, 2, 0.7], posture: initial}
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: auto
    nullspace: *ns
  - name: impedance
    type: impedance               # model-based: the nominal model, blind to the payload
    period: 0.001
    nullspace: *ns
  - name: tdic-no-nullspace
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: auto
    nullspace: {stiffness: 0, damping: 0}   # no null-space term: the elbow drifts
