# The U, S and OC scenarios of iiwa_sim.yaml with the loop closed through pixels: a camera on
# a stand in front of the table, below the arms' beam, looks across the workspace 42 deg from
# straight down (640x480, f = 615 px); the station renders its whole scene (arms, tools,
# gantry, table, cable) and the VFP gives the controller its DLO points. The start tool's red
# jaw is the marker. summary.json's final_points stay the plant's true shape; vfp_error_* say
# how far the estimate was.
#
# Left out, because this one camera cannot see them: OC2's initial shape (the mirrored S runs
# behind the left arm) and OC3's (the right arm comes down in front of the mirrored L); the L
# and M desired shapes put the cable's far half behind tool 2. They need a second camera.

_arms_camera: &arms_camera  # a template (names starting with _ are not scenarios)
  plant: !IiwaSim {}
  shape_source: !Camera {center: [0.33, 0.08], height: 0.95, yaw_deg: 0.0, tilt_deg: 42.0}

U1:
  <<: *arms_camera
  task:
    initial: {family: I}
    desired: {family: U, position: [0.1, 0.0]}
U2:
  <<: *arms_camera
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
U3:
  <<: *arms_camera
  task:
    initial: {family: HSW}
    desired: {family: U, position: [0.1, 0.0]}
U4:
  <<: *arms_camera
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: U, position: [0.1, 0.0]}
U5:
  <<: *arms_camera
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: U, position: [0.1, 0.0]}
S1:
  <<: *arms_camera
  task:
    initial: {family: I}
    desired: {family: S, position: [0.1, 0.0]}
S2:
  <<: *arms_camera
  task:
    initial: {family: QSW, mirror: true}
    desired: {family: S, position: [0.1, 0.0]}
S3:
  <<: *arms_camera
  task:
    initial: {family: HSW}
    desired: {family: S, position: [0.1, 0.0]}
S4:
  <<: *arms_camera
  task:
    initial: {family: I, rotation_deg: -15, position: [0.0, 0.05]}
    desired: {family: S, position: [0.1, 0.0]}
S5:
  <<: *arms_camera
  task:
    initial: {family: QSW, rotation_deg: 20}
    desired: {family: S, position: [0.1, 0.0]}
OC1:
  <<: *arms_camera
  task:
    initial: {family: U, mirror: true}
    desired: {family: U, position: [0.1, 0.0]}
OC4:
  <<: *arms_camera
  task:
    initial: {family: HSW, mirror: true}
    desired: {family: HSW, position: [0.1, 0.0]}
