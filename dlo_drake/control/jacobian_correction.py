"""Online correction of the diminishing-rigidity Jacobian (an extension of the paper).

The diminishing-rigidity model of `control.jacobian` is a fixed guess of how the points move with
the grippers. Where it is biased (e.g. a sharp corner, which a clamped elastic rod cannot hold)
the OCP can stop at a fixed point short of the threshold, as the paper's own L cases did. While
the controller dwells on one target it therefore learns a correction B from what it observes,
with Broyden's rank-one secant update (Broyden 1965; for DLOs, e.g. Navarro-Alarcon et al. 2016):

    J = J_dr(c, r) + B,     B <- B + rate (dc - J dr) dr^T / (dr^T dr)

with `dr` the measured gripper motion and `dc` the measured point motion of the last period. B
starts from zero on every new target, so tracking the planned shapes uses the model, and
`rate = 0` is the paper's controller exactly.
"""

import numpy as np

# Smallest measured gripper motion (m and rad, Euclidean) that carries information.
_MIN_MOTION = 1e-7


def broyden_update(
    correction: np.ndarray,
    jacobian: np.ndarray,
    point_change: np.ndarray,
    pose_change: np.ndarray,
    rate: float,
) -> np.ndarray:
    """The correction B after observing one motion.

    Args:
        correction: B, (2N, 6).
        jacobian: the Jacobian J = J_dr + B that was used for the motion, (2N, 6).
        point_change: dc, the measured change of the points, (2N,) in m.
        pose_change: dr, the measured change of the gripper poses, (6,) in m and rad.
        rate: the update gain in [0, 1]; 1 makes J reproduce the observed motion exactly.

    Returns:
        The new B (unchanged when the grippers did not move).
    """
    squared_motion = float(pose_change @ pose_change)
    if rate == 0.0 or squared_motion < _MIN_MOTION**2:
        return correction
    residual = point_change - jacobian @ pose_change
    return correction + rate * np.outer(residual, pose_change) / squared_motion
