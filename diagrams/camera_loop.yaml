# The U and OC scenarios of mass_spring.yaml (same names, shapes and defaults) with the loop
# closed through pixels: a rendered top-view camera (640x480, 1.3 m above the table) and the VFP
# give the controller its DLO points; the plant is the mass-spring model. summary.json's
# final_points stay the plant's true shape, and vfp_error_* say how far the estimate is.
#
# Every scenario below merges `arms` (YAML merge key) and then its own task; see mass_spring.yaml
# for which initial shapes the names stand for.

_camera: &camera  # a template (names starting with _ are not scenarios)
  shape_source: !Camera {}

U1:
  <<: *camera
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
U2:
  <<: *camera
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
U3:
  <<: *camera
  task:
    initial: {family: HSW}
    desired: {family: U, position: [0.1, 0.0]}
U4:
  <<: *camera
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: U, position: [0.1, 0.0]}
U5:
  <<: *camera
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: U, position: [0.1, 0.0]}

OC1:
  <<: *camera
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
OC2:
  <<: *camera
  task:
    initial: {family: S, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
OC3:
  <<: *camera
  task:
    initial: {family: L, mirror: true}
    desired: {family: L, position: [0.1, 0.0]}
OC4:
  <<: *camera
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
