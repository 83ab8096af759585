"""The gaze term of posture prediction (``Task.look_at``): its Jacobian against finite
differences, what it does to a predicted posture, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from harsim_opt.anthropometry import Subject
from harsim_opt.body import build_skeleton, pose
from harsim_opt.body.kinematics import segment_index
from harsim_opt.environment import Table, Workplace
from harsim_opt.errors import InputError
from harsim_opt.posture import HandTarget, PosturePredictor, Task, predict_posture
from harsim_opt.posture.gaze import EYE_ROTATION, eye_point, gaze_angles
from harsim_opt.task_file import check_references, task_from_dict


@pytest.fixture(scope="module")
def sk():
    return build_skeleton(Subject.from_percentiles("male", 50, 50))


def _table_task(look_at=None, height=0.80):
    wp = Workplace(table=Table(height=height, position=[0.20, 0.0]))
    targets = tuple(HandTarget(f"grip_{s}", [0.45, y, height + 0.06])
                    for s, y in (("l", 0.12), ("r", -0.12)))
    return Task("standing", targets=targets, look_at=look_at), wp


def _view(sk, q, look_at):
    """Gaze angles (rad, [down, left] from the normal line of sight) of ``look_at``."""
    eyes, sight = eye_point(sk)
    frame = pose(sk, q[None]).frames[0, segment_index("head")]
    at = frame[:3, :3] @ eyes.local + frame[:3, 3]
    return gaze_angles(sight.T @ frame[:3, :3].T @ (np.asarray(look_at) - at))


def _lean(sk, q):
    """Tilt of the L5-T1 line from the vertical, deg (positive forward)."""
    frames = pose(sk, q[None]).frames[0]
    a, b = frames[segment_index("L5"), :3, 3], frames[segment_index("T1"), :3, 3]
    return float(np.degrees(np.arctan2(b[0] - a[0], b[2] - a[2])))


def test_eyes_sit_on_the_face_at_eye_height(sk):
    """In neutral standing the eye point lies below the vertex by ANSUR's vertex-to-eye
    distance and in front of it, and looks 15 deg below the horizontal."""
    from harsim_opt.anthropometry import dimensions

    dims = dimensions(sk.subject)
    eyes, sight = eye_point(sk)
    frame = pose(sk, sk.neutral["standing"][None]).frames[0, segment_index("head")]
    world = frame[:3, :3] @ eyes.local + frame[:3, 3]
    seg, vertex = sk.landmarks["vertex"]
    vertex = frame[:3, :3] @ vertex + frame[:3, 3]
    assert world[2] == pytest.approx(vertex[2] - (dims.sitting_height
                                                  - dims.eye_height_sitting))
    assert 0.05 < world[0] - vertex[0] < 0.10
    line = frame[:3, :3] @ sight[:, 0]
    assert np.degrees(np.arctan2(-line[2], line[0])) == pytest.approx(15.0)


def test_gaze_jacobian_matches_finite_differences(sk):
    """Outside the eyes' comfortable turn the soft term's Jacobian is the derivative of
    its view angles (a point high up and to the left: both angles exceed it)."""
    task, wp = _table_task(look_at=(1.0, 1.5, 2.6))
    prob = PosturePredictor(sk, wp)._problem(task, wp, None)
    rng = np.random.default_rng(3)
    z = prob.start(None) + 0.05 * rng.standard_normal(prob.rmap.n)
    (term,) = prob._soft_costs(prob.state(z))
    assert np.all(np.abs(term.e) > 0.0)
    for _ in range(3):
        v = rng.standard_normal(prob.rmap.n)
        h = 1e-6
        (plus,) = prob._soft_costs(prob.state(z + h * v))
        (minus,) = prob._soft_costs(prob.state(z - h * v))
        np.testing.assert_allclose((plus.e - minus.e) / (2 * h), term.J @ v, rtol=1e-5,
                                   atol=1e-7)


def test_looking_at_the_hands_brings_them_into_view(sk):
    """Without ``look_at`` the head stays upright and the hands lie below the eyes'
    comfortable view; with it they are within it, the targets still met and the trunk
    leans back less (the lean that straightens the elbows now costs neck flexion)."""
    free = predict_posture(sk, *_table_task())
    task, wp = _table_task(look_at="hands")
    seen = predict_posture(sk, task, wp)
    hands = np.mean([t.position for t in task.targets], axis=0)
    assert seen.feasible and free.feasible
    assert _view(sk, free.q, hands)[0] > EYE_ROTATION + np.radians(5)
    assert abs(_view(sk, seen.q, hands)[0]) < EYE_ROTATION + np.radians(1)
    assert _lean(sk, seen.q) > _lean(sk, free.q) + 3.0


def test_the_head_turns_toward_a_point_to_the_left(sk):
    """A point at eye height far to the left (+y) is brought into view by turning left."""
    target = (0.3, 1.0, 1.6)
    pred = predict_posture(sk, Task("standing", look_at=target))
    assert abs(_view(sk, pred.q, target)[1]) < EYE_ROTATION + np.radians(1)
    eyes, sight = eye_point(sk)
    frame = pose(sk, pred.q[None]).frames[0, segment_index("head")]
    assert (frame[:3, :3] @ sight[:, 0])[1] > 0.3  # the line of sight points left


@pytest.mark.parametrize("value, fragment", [
    ([0.5, 1.2], "[x, y, z]"),
    ("hands", "needs hand targets"),
])
def test_bad_look_at_is_refused_with_its_field(value, fragment):
    with pytest.raises(InputError) as err:
        task_from_dict({"stance": "standing", "look_at": value})
    assert err.value.field == "task.look_at" and fragment in str(err.value)


def test_unknown_workplace_point_is_refused_when_read():
    task = task_from_dict({"stance": "standing", "look_at": "table.nowhere"})
    with pytest.raises(InputError) as err:
        check_references(task, Workplace(table=Table()))
    assert err.value.field == "task.look_at"
