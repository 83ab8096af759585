"""Loads the body carries join the balance of posture prediction: the balance point is
where the floor's vertical reaction must act (closed forms for a weight and for a
horizontal push), it stays inside the support polygon, and the body counterbalances."""

from __future__ import annotations

import numpy as np
import pytest

from harsim_opt.anthropometry import Subject
from harsim_opt.body import build_skeleton, landmark, pose
from harsim_opt.constants import GRAVITY
from harsim_opt.loads.model import PointLoad
from harsim_opt.posture import HandTarget, Settings, Task, predict_posture

MARGIN = Settings().balance_margin


@pytest.fixture(scope="module")
def sk():
    return build_skeleton(Subject.from_percentiles("female", 50, 50))


def _reach_task():
    """Both hands 0.55 m in front of the heels at 1.0 m: the arms' reach loads balance."""
    return Task("standing", targets=tuple(HandTarget(f"grip_{s}", [0.55, y, 1.0])
                                          for s, y in (("l", 0.15), ("r", -0.15))))


def test_a_weight_in_the_hands_is_balanced_as_a_combined_centre_of_mass(sk):
    """With 8 kg at each grip the balance point is the centre of mass of body and
    weights, computed here from the predicted posture's own kinematics."""
    m = 8.0
    loads = [PointLoad(f"hand_{s}", [0.0, 0.0, -m * GRAVITY], f"grip_{s}") for s in "lr"]
    pred = predict_posture(sk, _reach_task(), loads=loads)
    p = pose(sk, pred.q[None])
    M = sk.mass.sum()
    grips = sum(landmark(sk, p, f"grip_{s}")[0] for s in "lr")
    expected = (M * p.body_com[0] + m * grips) / (M + 2 * m)
    np.testing.assert_allclose(pred.centre_of_mass, expected, atol=1e-9)
    assert pred.feasible and pred.balance_margin >= MARGIN - 1e-6


def test_the_body_leans_back_to_carry_a_load_in_front(sk):
    """20 kg in each hand would pull the balance point past the toes: the predicted body
    moves its own centre of mass back, to the margin, where without them it need not."""
    free = predict_posture(sk, _reach_task())
    loads = [PointLoad(f"hand_{s}", [0.0, 0.0, -20.0 * GRAVITY], f"grip_{s}") for s in "lr"]
    held = predict_posture(sk, _reach_task(), loads=loads)
    com = [pose(sk, pr.q[None]).body_com[0, 0] for pr in (free, held)]
    assert "balance" not in free.active and "balance" in held.active
    assert com[1] < com[0] - 0.02
    assert held.feasible and held.balance_margin == pytest.approx(MARGIN, abs=1e-6)


def test_a_horizontal_push_moves_the_balance_point_by_its_moment(sk):
    """A 120 N forward push at the vertex tips the body forward: the floor's reaction must
    act F z / W in front of the centre of mass, and the body leans back to keep that
    point inside the polygon."""
    F = 120.0
    push = PointLoad("head", [F, 0.0, 0.0], "vertex")
    pred = predict_posture(sk, Task("standing"), loads=[push])
    p = pose(sk, pred.q[None])
    W = sk.mass.sum() * GRAVITY
    z = landmark(sk, p, "vertex")[0, 2]
    np.testing.assert_allclose(pred.centre_of_mass[:2],
                               p.body_com[0, :2] + [F * z / W, 0.0], atol=1e-9)
    upright = predict_posture(sk, Task("standing"))
    assert "balance" in pred.active
    assert p.body_com[0, 0] < pose(sk, upright.q[None]).body_com[0, 0] - 0.05
    assert pred.balance_margin == pytest.approx(MARGIN, abs=1e-6)


@pytest.mark.parametrize("moment", [[0.0, 30.0, 0.0], [20.0, 0.0, 0.0]])
def test_a_pure_moment_moves_the_balance_point_by_moment_over_weight(sk, moment):
    """A couple on the head: the floor's reaction must shift by M_y / W forward or by
    -M_x / W sideways (moment balance about the floor), whatever the posture."""
    load = PointLoad("head", [0.0, 0.0, 0.0], "vertex", moment=moment)
    pred = predict_posture(sk, Task("standing"), loads=[load])
    p = pose(sk, pred.q[None])
    W = sk.mass.sum() * GRAVITY
    shift = np.array([moment[1], -moment[0]]) / W
    np.testing.assert_allclose(pred.centre_of_mass[:2], p.body_com[0, :2] + shift, atol=1e-9)


def test_loads_that_lift_the_body_drop_the_balance_with_a_note(sk):
    lift = PointLoad("head", [0.0, 0.0, 0.97 * sk.mass.sum() * GRAVITY], "vertex")
    pred = predict_posture(sk, Task("standing"), loads=[lift])
    assert "balance" not in pred.active
    assert any("no balance constraint" in n for n in pred.notes)
