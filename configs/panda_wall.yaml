# Franka Panda (7 joints; the two finger joints locked at the SRDF posture, so the hand is one
# rigid body) with a pose task: 6 task coordinates, one redundant degree of freedom (the elbow's
# self-motion). The same study as configs/ur5_wall.yaml: press a flat surface along its normal,
# track a circle on it, hold the orientation, unknown payload in the plant.
#
# How the numbers were chosen (README, "Other arms: UR5 and Panda in contact"):
#  * posture q0: the SRDF reference posture q_neutral (tool pointing down, cond(J) = 8.2).
#  * Cartesian inertia of the nominal model along the path: eigenvalues of M_x in
#    [0.0066, 12.7]; translational block 4.3-12.1 kg, rotational block 0.0067-0.57 kg m^2
#    (plant: 5.5-14.1 kg, 0.0074-0.63 kg m^2).
#  * impedance, translational: as for the UR5, M_m = 4 kg (the smallest translational inertia
#    is 4.3 kg), w = 15 rad/s, zeta = 1.25 -> K_m = 900 N/m, D_m = 150 N s/m. Rotational:
#    M_m = 0.03 kg m^2 (inside the rotational range), w = 20 rad/s, zeta = 1.25 -> K_m =
#    12 N m/rad, D_m = 1.5 N m s/rad. Gamma1/Gamma2 factored: 30/7.5 and 40/10.
#  * M_bar = 0.5 M_x(q0) of the nominal model (full matrix): on the true plant along the path
#    rho = 0.74 (Omega = 1.36: the spectral norm of a matrix whose rows mix metres and radians;
#    rho, the per-sample contraction of the TDE error, is the unit-free measure). No diagonal
#    M_bar has Omega < 1 here (the best reaches 1.0), and half the smallest eigenvalue per block
#    gives rho = 0.995: both TDE controllers then lose the orientation (README).
#  * null space (eq. 23's projected posture term, Moore-Penrose for TDE, dynamically consistent
#    for the model-based law): posture = q0, stiffness 20 N m/rad per joint, damping
#    2 sqrt(K M_ii) per joint (M_ii at q0 = [0.53, 1.55, 0.98, 0.96, 0.043, 0.054, 0.0067]
#    kg m^2), i.e. critically damped joint modes. The fourth controller is TDIC without the
#    term, to show the elbow's drift; summary.json reports max/final_nullspace_drift.
#  * period = delay = 1 ms, plant dt = 0.5 ms RK4; surface as for the UR5: F_n = 11.44 N.
name: panda-wall
description: Panda (7 joints), pose task, pressing a flat surface while tracking a circle, unknown payload.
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
  integrator: rk4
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
  type: plane_wall
  normal: [0, 0, 1]               # outward normal, back toward the robot
  stiffness: 5000
  damping: 0
  unilateral: true
  location: {type: constant, value: [0, 0, 0], relative: true}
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
