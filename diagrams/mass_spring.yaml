# Closed-loop shape control on the quasi-static mass-spring plant (docs/method.md).
#
# Every scenario: DLO1 (L = 0.7 m, d = 7 mm, E = 126 MPa), N = 10, ISG with lambda = 10 mm,
# 0.030 m/s and 0.080 rad/s, 20 K iteration budget, e_mean < 0.01 L (the paper's defaults, set
# by the schema in dlo_drake/scenario.py). As in the authors' prototype the desired shapes stand
# at x = +0.1 m and the initial shapes start at the origin.
#
# The paper's own initial shapes (its Figs. 18-21) exist only as figures, so this file names its
# own five per desired shape; the same five for every desired shape U, L, S, M:
#   1: straight (I) along +x            2: quarter sine wave (QSW) mirrored across its chord
#   3: half sine wave (HSW)             4: straight (I) rotated -15 deg, started at y = +0.05 m
#   5: quarter sine wave (QSW) rotated +20 deg
# OC1..OC4 start from the desired shape mirrored across its chord (opposite concavity, the
# ends where the desired shape has them, before its +0.1 m shift in x):
#   OC1: U, OC2: S, OC3: L, OC4: HSW.


U1:
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
U2:
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
U3:
  task:
    initial: {family: HSW}
    desired: {family: U, position: [0.1, 0.0]}
U4:
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: U, position: [0.1, 0.0]}
U5:
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: U, position: [0.1, 0.0]}

L1:
  task:
    initial: {family: I}
    desired: {family: L, position: [0.1, 0.0]}
L2:
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
L3:
  task:
    initial: {family: HSW}
    desired: {family: L, position: [0.1, 0.0]}
L4:
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: L, position: [0.1, 0.0]}
L5:
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: L, position: [0.1, 0.0]}

S1:
  task:
    initial: {family: I}
    desired: {family: S, position: [0.1, 0.0]}
S2:
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
S3:
  task:
    initial: {family: HSW}
    desired: {family: S, position: [0.1, 0.0]}
S4:
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: S, position: [0.1, 0.0]}
S5:
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: S, position: [0.1, 0.0]}

M1:
  task:
    initial: {family: I}
    desired: {family: M, position: [0.1, 0.0]}
M2:
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: M, position: [0.1, 0.0]}
M3:
  task:
    initial: {family: HSW}
    desired: {family: M, position: [0.1, 0.0]}
M4:
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: M, position: [0.1, 0.0]}
M5:
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: M, position: [0.1, 0.0]}

OC1:
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
OC2:
  task:
    initial: {family: S, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
OC3:
  task:
    initial: {family: L, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
OC4:
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
