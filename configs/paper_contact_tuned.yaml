# The paper's contact study with the four changes it needs to settle in discrete time
# (see README, "Reproduction report"). Everything else is Table I / eq. 55 as printed.
#  1. period = h = 1 ms instead of h = 5 ms: with M_bar << M_x the TDE closes an acceleration
#     loop with lag ~ T * M_x / M_bar; at 5 ms (and M_bar = 0.01) that lag destabilises both
#     TDE controllers.
#  2. M_bar_x = 0.1 I instead of 0.01 I: still 7x below the smallest eigenvalue of M_x on the
#     path (0.70 kg, `rtdic check`), so Omega < 1 holds, but the loop lag is 10x shorter.
#  3. gamma1, gamma2 omitted: factored from K_m = 60, D_m = 35, M_m = 1 (eq. 14) as
#     Gamma1 = 33.19, Gamma2 = 1.81, so that the controller realises the impedance it is
#     measured against; Table I's Gamma1 = Gamma2 = 10 realise K_m = 100, D_m = 20 instead.
#  4. the robust term realised implicitly (backward Euler, set-valued sign: no numerical
#     chattering) with gains for the TDE's lag (`sta.gains: auto`: Table I's gains x 0.1 at the
#     55 ms lag of this M_bar, `rtdic check` prints them). With Table I's gains sampled
#     explicitly the proposed law's eta bursts into oscillation (rms eta 0.54 / 0.17 in contact,
#     2-7x TDIC's); with (4) it is 0.0056 / 0.0045, 13-19x below TDIC's (README, "The robust
#     term"). The literal Table I law: `--set controllers.proposed.sta="{gamma01: 15,
#     gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}"`.
name: paper-contact-tuned
description: Two-link arm against a moving spring wall, 1 ms sampling, M_bar = 0.1 I, consistent gains.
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
    period: 0.001                 # [s] changed (1): 1 ms instead of 5 ms
    delay: 0.001                  # h = 1 ms, changed (1)
    m_bar: [0.1, 0.1]             # changed (2): 0.1 I instead of 0.01 I
    # gamma1, gamma2 omitted: changed (3), factored from the impedance (eq. 14)
    estimator: velocity_difference
    sta: {discretization: implicit, gains: auto}   # changed (4): see the header
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: [0.1, 0.1]
    estimator: velocity_difference
  - name: impedance
    type: impedance               # model-based impedance control, exact model
    period: 0.001
