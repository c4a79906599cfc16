"""Forward kinematics: the static pose, the straight q = 0 pose, and the analytic Jacobian."""
import numpy as np
import pytest

from gaittool.model.fk import forward_kinematics, joint_centres, marker_jacobian, marker_positions
from gaittool.model.calibrate import calibrate_static
from gaittool.model.skeleton import neutral_pose
from tests.model.standing import SUBJECT, standing_markers, standing_trial


@pytest.fixture(scope="module")
def model():
    return calibrate_static(standing_trial(), SUBJECT)


def test_static_pose_reproduces_static_markers(model):
    x = marker_positions(model, model.q_static[None])[0]
    truth = standing_markers()
    for i, name in enumerate(model.marker_names):
        np.testing.assert_allclose(x[i], truth[name], atol=1e-12)


def test_q_zero_stands_straight(model):
    # all rotations zero except the ankles: each femur and shank frame equals the pelvis frame
    # but for the knee's constant offsets, so the hip and knee centres are vertically aligned.
    P = forward_kinematics(model, neutral_pose()[None])
    jc = joint_centres(model, P)
    for side in "RL":
        np.testing.assert_allclose(jc[f"{side}HJC"][0, :2], jc[f"{side}KJC"][0, :2], atol=1e-12)
        femur = P.R[0, 3 if side == "R" else 4]
        np.testing.assert_allclose(femur, np.eye(3), atol=1e-12)
        foot = P.R[0, 7 if side == "R" else 8]
        # feet flat: the foot Z axis (posterior) stays horizontal up to the ankle's constant offset
        assert abs(foot[2, 2]) < 0.2


def test_jacobian_matches_central_differences(model):
    rng = np.random.default_rng(3)
    q = model.q_static[None].repeat(4, 0) + rng.normal(scale=0.3, size=(4, 21))
    P = forward_kinematics(model, q)
    J = marker_jacobian(model, P)
    h = 1e-6
    for j in range(21):
        dq = np.zeros(21)
        dq[j] = h
        Jn = (marker_positions(model, q + dq) - marker_positions(model, q - dq)) / (2 * h)
        np.testing.assert_allclose(J[..., j], Jn, rtol=1e-6, atol=1e-8)


def test_batched_equals_per_frame(model):
    rng = np.random.default_rng(4)
    q = model.q_static[None].repeat(5, 0) + rng.normal(scale=0.2, size=(5, 21))
    batched = marker_positions(model, q)
    for t in range(5):
        np.testing.assert_allclose(marker_positions(model, q[t])[0], batched[t], atol=1e-14)
