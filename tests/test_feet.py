"""The floor's split between the feet (:mod:`harsim_opt.loads.feet`): what a floor can give,
and the admissible split of the clamps' reactions."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harsim_opt.anthropometry import segment_masses
from harsim_opt.body import build_skeleton
from harsim_opt.constants import GRAVITY
from harsim_opt.evaluate import evaluate
from harsim_opt.loads.feet import admissible_split, floor_rows
from harsim_opt.loads.model import PointLoad
from harsim_opt.names import JOINTS, SEGMENTS
from harsim_opt.scenario import evaluate_scenario, load_scenario, predict_scenario_posture

#: A 0.26 m by 0.10 m sole around (0.1, 0.1) and another around (0.1, -0.1), m.
SOLES = np.array([[[-0.03, 0.05], [0.23, 0.05], [0.23, 0.15], [-0.03, 0.15]],
                  [[-0.03, -0.15], [0.23, -0.15], [0.23, -0.05], [-0.03, -0.05]]])
#: Clamp points above the floor and off the soles' centres, m.
POINTS = np.array([[0.07, 0.11, 0.06], [0.13, -0.08, 0.04]])


def _wrench_about(point, pts, forces):
    """Force and moment about ``point`` of point ``forces`` (k, 3) at ``pts`` (k, 3)."""
    return forces.sum(0), np.cross(pts - point, forces).sum(0)


def _floor_forces(draw_weights, sole, horizontal):
    """Point forces a floor can give: at the sole's corners, pushing up, any horizontal
    part, all at z = 0."""
    pts = np.column_stack([sole, np.zeros(4)])
    forces = np.column_stack([horizontal, np.asarray(draw_weights, float)])
    return pts, forces


weights = st.lists(st.floats(0.0, 500.0), min_size=4, max_size=4)
shears = st.lists(st.lists(st.floats(-50.0, 50.0), min_size=2, max_size=2),
                  min_size=4, max_size=4)


@settings(max_examples=60, deadline=None)
@given(weights, shears)
def test_what_a_floor_gives_through_a_sole_is_admissible(w, h):
    """Any pushing forces at the sole's corners (with any horizontal part) make a wrench
    the rows accept, about a clamp point above the floor."""
    pts, forces = _floor_forces(w, SOLES[0], np.array(h))
    f, m = _wrench_about(POINTS[0], pts, forces)
    assert (floor_rows(POINTS[0], SOLES[0]) @ np.concatenate([f, m]) >= -1e-9).all()


def test_a_pull_or_a_centre_of_pressure_beyond_the_toe_is_not():
    rows = floor_rows(POINTS[0], SOLES[0])
    pts = np.array([[0.10, 0.10, 0.0]])
    for at, fz in (([0.10, 0.10, 0.0], -100.0), ([0.30, 0.10, 0.0], 100.0),
                   ([0.10, 0.17, 0.0], 100.0)):
        pts[0] = at
        f, m = _wrench_about(POINTS[0], pts, np.array([[0.0, 0.0, fz]]))
        assert (rows @ np.concatenate([f, m]) < -1e-6).any(), at


def _split(fz_left, cop_left, total_force, total_cop):
    """Clamp-like reactions: the left foot pressing ``fz_left`` at ``cop_left``, the right
    one the rest of a vertical total pressing at ``total_cop``; horizontal forces as
    given, about each foot's clamp point."""
    total = np.array([*total_force[:2], total_force[2]])
    left = np.array([0.0, 0.0, fz_left])
    pts = np.array([[*cop_left, 0.0]])
    f_l, m_l = _wrench_about(POINTS[0], pts, left[None])
    # the right foot's share keeps the total wrench about the origin
    f_t, m_t = _wrench_about(np.zeros(3), np.array([[*total_cop, 0.0]]), total[None])
    f_r = f_t - f_l
    m_r = m_t - (m_l + np.cross(POINTS[0], f_l)) - np.cross(POINTS[1], f_r)
    return np.array([[f_l, f_r]]), np.array([[m_l, m_r]])


def _total(force, moment):
    return force.sum(1), (moment + np.cross(POINTS[None], force)).sum(1)


@settings(max_examples=40, deadline=None)
@given(st.floats(-300.0, 900.0), st.floats(-0.2, 0.4), st.floats(0.0, 0.2),
       st.floats(100.0, 900.0), st.floats(0.0, 0.2), st.floats(-0.09, 0.09),
       st.floats(-40.0, 40.0))
def test_the_split_is_admissible_and_keeps_the_total(fz, x, y, total, tx, ty, shear):
    """A left foot pulled or pressed outside its sole, with an admissible total (its
    centre of pressure between the soles' toes and heels and across both): the new split
    pushes through both soles and the feet's total force and moment stay as they were;
    an admissible split is kept as it is."""
    force, moment = _split(fz, (x, y), (shear, 0.0, total), (tx, ty))
    new_f, new_m, changed = admissible_split(force, moment, POINTS[None], SOLES[None], 0.26)
    for f in range(2):
        rows = floor_rows(POINTS[f], SOLES[f])
        assert (rows @ np.concatenate([new_f[0, f], new_m[0, f]]) >= -1e-5).all()
    for a, b in zip(_total(new_f, new_m), _total(force, moment), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    admissible = all((floor_rows(POINTS[f], SOLES[f])
                      @ np.concatenate([force[0, f], moment[0, f]]) >= -1e-6).all()
                     for f in range(2))
    assert changed[0] == (not admissible)
    if admissible:
        np.testing.assert_array_equal(new_f, force)
    else:  # the closest admissible split, as cvxpy finds it
        ref_f, ref_m = _closest(force[0], moment[0], 0.26)
        np.testing.assert_allclose(new_f[0], ref_f, atol=1e-3)
        np.testing.assert_allclose(new_m[0], ref_m, atol=1e-3)


def _closest(force, moment, length):
    """The reference: the same least change, written directly in cvxpy (Clarabel)."""
    import cvxpy as cp

    f, m = cp.Variable((2, 3)), cp.Variable((2, 3))
    cons = [cp.sum(f, axis=0) == force.sum(0),
            sum(m[k] + cp.hstack([POINTS[k, 1] * f[k, 2] - POINTS[k, 2] * f[k, 1],
                                  POINTS[k, 2] * f[k, 0] - POINTS[k, 0] * f[k, 2],
                                  POINTS[k, 0] * f[k, 1] - POINTS[k, 1] * f[k, 0]])
                for k in range(2))
            == (moment + np.cross(POINTS, force)).sum(0)]
    cons += [floor_rows(POINTS[k], SOLES[k]) @ cp.hstack([f[k], m[k]]) >= 0 for k in range(2)]
    cp.Problem(cp.Minimize(cp.sum_squares(f - force) + cp.sum_squares(m - moment) / length ** 2),
               cons).solve(solver=cp.CLARABEL, tol_gap_abs=1e-11, tol_gap_rel=1e-11,
                           tol_feas=1e-11)  # as tight as the code's QP (its 1e-3 check)
    return f.value, m.value


def test_a_total_no_split_can_give_is_left_as_it_is():
    """Pressing in front of both toes: no split is admissible, the clamps' one stays (the
    evaluator's balance warning covers it)."""
    force, moment = _split(400.0, (0.1, 0.1), (0.0, 0.0, 800.0), (0.5, 0.0))
    new_f, new_m, changed = admissible_split(force, moment, POINTS[None], SOLES[None], 0.26)
    assert not changed[0]
    np.testing.assert_array_equal(new_f, force)


def test_the_one_handed_supported_lift_stands_on_both_feet():
    """The example's supported one-handed lift: the clamps pulled the left foot down by
    127 N; now both feet push through their soles, and the spine is as before (1.61 MPa
    at L5/S1: nothing above the feet changes)."""
    sc = load_scenario(Path(__file__).parents[1] / "studies" / "scenarios"
                       / "lift_crate_floor_one_handed_supported.toml")
    ev, _ = evaluate_scenario(sc)
    feet = [s for s in ev.supports if s.label.startswith("floor under")]
    assert len(feet) == 2
    for s in feet:
        assert s.force[0, 2] > -1e-6, s.label
    assert ev.idp[0].max() / 1e6 == pytest.approx(1.614, abs=5e-4)
    assert np.abs(ev.equilibrium_residual).max() < 1e-6
    assert not any("would have to pull" in w.message for w in ev.warnings)
    # the ankle carries the foot: the floor's push and the foot's and toes' weight
    left = next(s for s in feet if s.segment == "foot_l")
    masses = segment_masses(sc.subject)
    weight = (masses[SEGMENTS.index("foot_l")] + masses[SEGMENTS.index("toes_l")]) * GRAVITY
    expected = left.force[0] - [0.0, 0.0, weight]
    ankle = ev.loads[0, JOINTS.index("ankle_l"), :3]
    assert np.linalg.norm(ankle) == pytest.approx(np.linalg.norm(expected), rel=1e-9)


def test_a_foot_no_split_lets_a_floor_hold_is_warned_of():
    """Sitting, with the left foot pulled up by 150 N: the feet's share of the floor
    reaction (the seat takes its own by stiffness) cannot be given by a floor, and the
    evaluation says which foot."""
    sc = load_scenario(Path(__file__).parents[1] / "studies" / "validation"
                       / "case07_sitting_unsupported.toml")
    sk = build_skeleton(sc.subject)
    pred = predict_scenario_posture(sc, sk)
    lift = PointLoad("foot_l", [0.0, 0.0, 150.0])
    pulled = evaluate(sk, pred.q[None], list(pred.loads) + [lift], pred.supports)
    assert not any("would have to pull" in w.message
                   for w in evaluate(sk, pred.q[None], pred.loads, pred.supports).warnings)
    assert any(str(w).startswith("posture 0: floor under foot_l would have to pull")
               for w in pulled.warnings), pulled.warnings
