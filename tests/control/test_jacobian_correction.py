import numpy as np

from dlo_drake.control.jacobian_correction import broyden_update

rng = np.random.default_rng(3)
J = rng.normal(size=(20, 6))
B = rng.normal(size=(20, 6)) * 0.1
DR = rng.normal(size=6) * 1e-3
DC = rng.normal(size=20) * 1e-3


def test_full_rate_reproduces_the_observed_motion():
    """With rate 1 the corrected Jacobian maps the observed dr to the observed dc (secant)."""
    new_B = broyden_update(B, J, DC, DR, 1.0)
    np.testing.assert_allclose((J - B + new_B) @ DR, DC, atol=1e-15)


def test_update_is_rank_one_along_the_motion():
    """The change of B is rate x residual x dr^T / |dr|^2 and leaves directions orthogonal to dr
    unchanged."""
    new_B = broyden_update(B, J, DC, DR, 0.4)
    orthogonal = np.linalg.svd(DR[np.newaxis])[2][1:]  # 5 directions orthogonal to dr
    np.testing.assert_allclose((new_B - B) @ orthogonal.T, 0.0, atol=1e-15)
    np.testing.assert_allclose((new_B - B) @ DR, 0.4 * (DC - J @ DR), atol=1e-15)


def test_no_update_without_motion_or_with_rate_zero():
    """Rate 0 (the paper's controller) and a still gripper leave B as it is."""
    assert broyden_update(B, J, DC, DR, 0.0) is B
    assert broyden_update(B, J, DC, np.zeros(6), 0.5) is B
