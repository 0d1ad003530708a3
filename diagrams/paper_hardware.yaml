# The paper's hardware experiment (its section 7) in simulation: a cable of L = 350 mm and
# d = 9 mm, N = 10, lambda = 10 mm, 0.030 m/s and 0.080 rad/s, 20 K iterations and the
# hardware's convergence threshold e_mean < 10 mm, on the physical cable
# (`plant: !MultibodyCable {}`: rigid links on a table under gravity with Coulomb friction,
# docs/method.md "5.1 The MultibodyPlant cable") with the loop closed through pixels: a rendered
# top-view camera (640x480, 1.3 m above the table) and the VFP give the controller its DLO
# points, as the paper's RealSense D435 and VFP algorithm did. summary.json's final_points stay
# the plant's true shape, and vfp_error_* say how far the estimate was.
#
# The paper does not give its cable's Young's modulus; E stays DLO1's 126 MPa. Its initial
# shapes (its Figs. 26 and 28) exist only as figures, so the U, L, S, M cases start straight
# (I, as U1, L1, S1, M1 of mass_spring.yaml) and the four opposite-concavity cases are
# OC1..OC4 of mass_spring.yaml (the desired shape mirrored across its chord: U, S, L and a half
# sine wave). Compare with the paper's Tables 7 (U, L, S, M: e_mean 5.2 to 11.7 mm) and 8
# (opposite concavity: below 12.5 mm).

_hardware: &hardware  # a template (names starting with _ are not scenarios)
  plant: !MultibodyCable {}
  shape_source: !Camera {}
  dlo: {length: 0.35, diameter: 0.009}
  controller: {threshold: 0.010}

P7_U:
  <<: *hardware
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
P7_L:
  <<: *hardware
  task:
    initial: {family: I}
    desired: {family: L, position: [0.1, 0.0]}
P7_S:
  <<: *hardware
  task:
    initial: {family: I}
    desired: {family: S, position: [0.1, 0.0]}
P7_M:
  <<: *hardware
  task:
    initial: {family: I}
    desired: {family: M, position: [0.1, 0.0]}

P7_OC1:
  <<: *hardware
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
P7_OC2:
  <<: *hardware
  task:
    initial: {family: S, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
P7_OC3:
  <<: *hardware
  task:
    initial: {family: L, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
P7_OC4:
  <<: *hardware
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
