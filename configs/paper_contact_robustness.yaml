# A robustness study of the tuned contact study (configs/paper_contact_tuned.yaml, whose
# header explains its four changes from Table I): the same experiment, plus an `uncertainty`
# section that `rtdic montecarlo` draws from. `rtdic run` of this file simulates the nominal
# values (the uncertainty is ignored, and the summary says so).
#
#   rtdic montecarlo configs/paper_contact_robustness.yaml --samples 200 --seed 1
name: paper-contact-robustness
description: The tuned contact study under plant, payload, delay, noise, wall and initial-state uncertainty.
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
uncertainty:                      # what each Monte Carlo sample draws (rtdic keys uncertainty)
  mass_scale: {dist: uniform, low: 0.7, high: 1.3}          # the plant's links +-30 %
  payload_mass: {dist: uniform, low: 0.0, high: 0.5}        # [kg] unknown to the controllers
  payload_xyz: {dist: normal, mean: 0.0, std: 0.02, low: -0.05, high: 0.05}   # [m] in the tip's link
  delay_periods: {dist: uniform, low: 1, high: 3}           # h = 1, 2 or 3 ms
  force_noise_std: {dist: uniform, low: 0.0, high: 0.5}     # [N] measured-force noise
  wall_stiffness_scale: {dist: uniform, low: 0.5, high: 2.0}
  wall_offset: {dist: normal, mean: 0.0, std: 0.01, low: -0.03, high: 0.03}   # [m]
  initial_offset: {dist: normal, mean: 0.0, std: 0.02, low: -0.05, high: 0.05} # [rad]
