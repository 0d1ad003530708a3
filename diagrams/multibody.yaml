# The 24 scenarios of mass_spring.yaml (same names, tasks and defaults) on the physical cable:
# `plant: !MultibodyCable {}`, a chain of rigid capsule links in a Drake MultibodyPlant lying on
# the table under gravity with Coulomb friction, its ends clamped in two planar tools
# (docs/method.md, "5.1 The MultibodyPlant cable"). Every scenario merges `_base` (a YAML merge
# key) and then its own task; see mass_spring.yaml for which initial shapes the names stand for.
# The controller sees the cable's true feature points (ground truth).

_base: &base  # a template (names starting with _ are not scenarios)
  plant: !MultibodyCable {}

U1:
  <<: *base
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
U2:
  <<: *base
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
U3:
  <<: *base
  task:
    initial: {family: HSW}
    desired: {family: U, position: [0.1, 0.0]}
U4:
  <<: *base
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: U, position: [0.1, 0.0]}
U5:
  <<: *base
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: U, position: [0.1, 0.0]}

L1:
  <<: *base
  task:
    initial: {family: I}
    desired: {family: L, position: [0.1, 0.0]}
L2:
  <<: *base
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
L3:
  <<: *base
  task:
    initial: {family: HSW}
    desired: {family: L, position: [0.1, 0.0]}
L4:
  <<: *base
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: L, position: [0.1, 0.0]}
L5:
  <<: *base
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: L, position: [0.1, 0.0]}

S1:
  <<: *base
  task:
    initial: {family: I}
    desired: {family: S, position: [0.1, 0.0]}
S2:
  <<: *base
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
S3:
  <<: *base
  task:
    initial: {family: HSW}
    desired: {family: S, position: [0.1, 0.0]}
S4:
  <<: *base
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: S, position: [0.1, 0.0]}
S5:
  <<: *base
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: S, position: [0.1, 0.0]}

M1:
  <<: *base
  task:
    initial: {family: I}
    desired: {family: M, position: [0.1, 0.0]}
M2:
  <<: *base
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: M, position: [0.1, 0.0]}
M3:
  <<: *base
  task:
    initial: {family: HSW}
    desired: {family: M, position: [0.1, 0.0]}
M4:
  <<: *base
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: M, position: [0.1, 0.0]}
M5:
  <<: *base
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: M, position: [0.1, 0.0]}

OC1:
  <<: *base
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
OC2:
  <<: *base
  task:
    initial: {family: S, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
OC3:
  <<: *base
  task:
    initial: {family: L, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
OC4:
  <<: *base
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
