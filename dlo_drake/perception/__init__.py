"""Perception: the DLO's points from a top-view camera (docs/method.md, Perception).

- `vfp`: virtual feature points, the pure OpenCV detector (`detect`, `VfpConfig`, `VfpResult`,
  the typed `VfpError`s, `debug_image`, and `vfp_command` for the CLI).
- `calibration`: `PlaneCalibration`, pixels <-> table-plane metres (a plane homography).
- `camera`, `pixel_area`: the simulated camera (a Drake RgbdSensor) and its pixel-area
  integration; `vfp_system`: the VFP as the loop's shape source.

Nothing is imported here, so that importing the package needs neither OpenCV nor Drake; import
the modules themselves.
"""
