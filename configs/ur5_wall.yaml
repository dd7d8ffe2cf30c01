# UR5 (6 joints, task: pose) pressing a flat surface along its normal while its tool tracks a
# circle on it, orientation held, with a payload in the simulated plant that no controller
# knows. The paper's comparison (proposed, TDIC, model-based impedance) on a real arm.
#
# How the numbers were chosen (README, "Other arms: UR5 and Panda in contact"):
#  * posture q0: elbow up, tool pointing down (-z), cond(J) = 8.2, the UR family's reference
#    posture in rtdic (the SRDF's all-zero posture is singular).
#  * Cartesian inertia of the nominal model along the path (`rtdic check` / robot.cartesian_model):
#    eigenvalues of M_x in [0.0171, 10.3] (mixed kg / kg m^2); translational block 3.7-10.3 kg,
#    rotational block 0.017-0.31 kg m^2. The plant (mass x 1.1, 1 kg payload): 5.1-12.3 kg and
#    0.019-0.34 kg m^2.
#  * impedance, translational: M_m = 4 kg (the scale of the smallest translational inertia),
#    K_m = M_m w^2 with w = 15 rad/s -> 900 N/m, D_m = 2 zeta sqrt(K_m M_m) with zeta = 1.25 ->
#    150 N s/m (over-damped so that Gamma1 = 30, Gamma2 = 7.5 factor as real numbers).
#    Rotational: M_m = 0.1 kg m^2 (inside the rotational block's range), w = 20 rad/s,
#    zeta = 1.25 -> K_m = 40 N m/rad, D_m = 5 N m s/rad (Gamma1 = 40, Gamma2 = 10).
#  * M_bar = 0.5 M_x(q0) of the nominal model, a constant full matrix: the TDE error contracts
#    per sample by rho = max|1 - mu|, mu the eigenvalues of M_x^-1 M_bar; 0.5 leaves room for a
#    plant up to 4x lighter and any heavier (rho < 1 iff M_bar < 2 M_x). On the true plant along
#    the path: Omega = 0.71, rho = 0.66. No diagonal M_bar does as well: the best diagonal has
#    Omega = 0.92 at q0, and half the smallest eigenvalue per block ([1.9 kg, 0.0086 kg m^2])
#    gives Omega = 1.22, rho = 0.975 (a 40-sample TDE lag on one axis; measured in the README).
#  * period = delay = 1 ms; plant dt = 0.5 ms, RK4 (1 ms changes no reported digit).
#  * surface: plane through the initial tool point, normal +z (back toward the robot), K_e =
#    5000 N/m; the circle (r = 4 cm, 1 rad/s) lies p = 1.5 cm inside it, so at rest along the
#    normal K_m e_n = -F_n and F_n = K_m K_e / (K_m + K_e) p = 11.44 N.
name: ur5-wall
description: UR5, pose task, pressing a flat surface while tracking a circle on it, unknown 1 kg payload.
duration: 5.0                     # [s] 0.8 turns of the circle
robot:
  example: ur5
  ee_frame: tool0
  task: pose
initial:
  q: [0.0, -1.2, 1.6, -1.97, -1.57, 0.0]   # tool at (0.61, 0.11, 0.25) m, pointing down
  v: auto                         # J v = xdot_d(0): starts on the circle at its speed
plant:
  dt: 0.0005
  integrator: rk4
  mass_scale: 1.1                 # every link 10 % heavier than the controllers' model
  payload: {mass: 1.0, link: wrist_3_link, xyz: [0.0, 0.12, 0.0]}   # 4 cm beyond the flange
trajectory:                       # circle of radius 4 cm around (x0 - 4 cm, y0), 1.5 cm deep
  type: cosine
  relative: true
  offset: [-0.04, 0.0, -0.015]
  amplitude: [0.04, 0.04, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]   # y = y0 + r sin t
  orientation: initial            # hold the tool-down orientation of q0
environment:
  type: plane_wall
  normal: [0, 0, 1]               # outward normal, back toward the robot
  stiffness: 5000                 # K_e [N/m]
  damping: 0
  unilateral: true
  location: {type: constant, value: [0, 0, 0], relative: true}   # through the initial tool point
impedance:                        # per axis [x, y, z, rx, ry, rz]
  M_m: [4, 4, 4, 0.1, 0.1, 0.1]
  D_m: [150, 150, 150, 5, 5, 5]
  K_m: [900, 900, 900, 40, 40, 40]
metrics: {steady_from: 2.0}       # [s] after the contact transient (time constants <= 0.13 s)
controllers:
  - name: proposed
    type: rtdic
    period: 0.001
    delay: 0.001
    m_bar: auto                   # 0.5 M_x(q0) of the nominal model, resolved at load
    # gamma1, gamma2 omitted: factored from the impedance (eq. 14)
    sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03,
          discretization: implicit}   # Table I gains, implicit; auto gives these (lag 3-4 ms)
  - name: tdic
    type: tdic
    period: 0.001
    delay: 0.001
    m_bar: auto
  - name: impedance
    type: impedance               # model-based: the nominal model, blind to the payload
    period: 0.001
