# The scenarios of mass_spring.yaml (same names, same shapes, same defaults) on two KUKA iiwa
# arms over LCM (drake-iiwa-driver protocol): the real arms, or `dlo-drake fake-station` on the
# same file. The controller is the same, only the plant differs; see dlo_drake/scenario.py
# IiwaLcm for the channels, timeouts and safety limits, and README.md, Deployment. With real
# arms the initial shape is the measured one; the fake station starts from the task's.
#
# Every scenario below merges `arms` (YAML merge key) and then its own task; see mass_spring.yaml
# for which initial shapes the names stand for.

_arms: &arms  # a template (names starting with _ are not scenarios)
  plant: !IiwaLcm {}

U1:
  <<: *arms
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
U2:
  <<: *arms
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
U3:
  <<: *arms
  task:
    initial: {family: HSW}
    desired: {family: U, position: [0.1, 0.0]}
U4:
  <<: *arms
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: U, position: [0.1, 0.0]}
U5:
  <<: *arms
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: U, position: [0.1, 0.0]}

L1:
  <<: *arms
  task:
    initial: {family: I}
    desired: {family: L, position: [0.1, 0.0]}
L2:
  <<: *arms
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
L3:
  <<: *arms
  task:
    initial: {family: HSW}
    desired: {family: L, position: [0.1, 0.0]}
L4:
  <<: *arms
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: L, position: [0.1, 0.0]}
L5:
  <<: *arms
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: L, position: [0.1, 0.0]}

S1:
  <<: *arms
  task:
    initial: {family: I}
    desired: {family: S, position: [0.1, 0.0]}
S2:
  <<: *arms
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
S3:
  <<: *arms
  task:
    initial: {family: HSW}
    desired: {family: S, position: [0.1, 0.0]}
S4:
  <<: *arms
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: S, position: [0.1, 0.0]}
S5:
  <<: *arms
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: S, position: [0.1, 0.0]}

M1:
  <<: *arms
  task:
    initial: {family: I}
    desired: {family: M, position: [0.1, 0.0]}
M2:
  <<: *arms
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: M, position: [0.1, 0.0]}
M3:
  <<: *arms
  task:
    initial: {family: HSW}
    desired: {family: M, position: [0.1, 0.0]}
M4:
  <<: *arms
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: M, position: [0.1, 0.0]}
M5:
  <<: *arms
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: M, position: [0.1, 0.0]}

OC1:
  <<: *arms
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
OC2:
  <<: *arms
  task:
    initial: {family: S, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
OC3:
  <<: *arms
  task:
    initial: {family: L, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
OC4:
  <<: *arms
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
