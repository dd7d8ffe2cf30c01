# Section V of Banerjee et al., "Robust Artificial Delay based Impedance Control of Robotic
# Manipulators with Uncertain Dynamics": the two-link arm in contact with a moving spring wall.
# Every number of Table I is used as printed; see README "Reproduction report" for what it gives.
name: paper-contact
description: Two-link arm against a moving spring wall (F_e != 0), Table I gains as printed.
duration: 10.0                    # [s] the paper's plots span 10 s
robot:
  urdf: ../robots/two_link/two_link.urdf   # m1 = 0.8, m2 = 0.7 kg, l1 = 0.6, l2 = 0.5 m (Sec. V)
  ee_frame: tip
  task: [x, y]
  gravity: [0, -9.8, 0]           # g = 9.8 m/s^2 along -y (eq. 54)
initial:
  q: auto                         # IK onto x_d(0) = (0, 0.25) m; not stated in the paper
  v: auto                         # J v = xdot_d(0) = 0
plant:
  dt: 0.0005                      # [s] RK4 step (the paper does not give its solver)
  integrator: rk4
trajectory:                       # eq. 55: x_d = 0.1 - 0.1 cos 2t, y_d = 0.35 - 0.1 cos 2t
  type: cosine
  offset: [0.1, 0.35]
  amplitude: [-0.1, -0.1]
  omega: 2.0
environment:                      # F_e = K_e (x_e - x), K_e = 50 I (eq. 55)
  type: spring_wall
  stiffness: [50, 50]             # K_e [N/m]
  unilateral: true                # not stated in the paper; a real wall only pushes
  location:                       # x_e = 0.05 - 0.1 cos 2t, y_e = 0.3 - 0.1 cos 2t (eq. 55)
    type: cosine
    offset: [0.05, 0.3]
    amplitude: [-0.1, -0.1]
    omega: 2.0
disturbance: {type: sine, amplitude: [0.5, 0.5], omega: 1.0}   # d_x = 0.5 sin t (eq. 55)
impedance: {M_m: [1, 1], D_m: [35, 35], K_m: [60, 60]}        # Table I
metrics: {steady_from: 5.0}       # [s] the paper's claim concerns the settled response
controllers:
  - name: proposed
    type: rtdic
    period: 0.005                 # [s] not stated; taken equal to h
    delay: 0.005                  # h = 5 ms (Table I)
    m_bar: [0.01, 0.01]           # M_bar_x = 0.01 I (Table I)
    gamma1: [10, 10]              # Gamma_1 = 10 I (Table I); implies K_p = 100, K_d = 20 (eq. 14)
    gamma2: [10, 10]              # Gamma_2 = 10 I (Table I), inconsistent with K_m, D_m above
    estimator: velocity_difference  # xddot(t-h) from measured velocities (not stated)
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}   # Table I
  - name: tdic
    type: tdic                    # the paper's baseline: the same law with delta_a = 0
    period: 0.005
    delay: 0.005
    m_bar: [0.01, 0.01]
    gamma1: [10, 10]
    gamma2: [10, 10]
    estimator: velocity_difference
  - name: impedance
    type: impedance               # not in the paper: model-based impedance control, exact model
    period: 0.005
