"""The batch Dubins lengths (gpsnav.guidance.dubins_batch) equal the scalar ones
(gpsnav.guidance.dubins) within 1e-9 m: seeded random poses, and the degenerate ones where a
word appears or vanishes (coincident circles, D = 2r, D = 4r, a goal on or 3r from a turn
circle, an arrival course a hair off the straight), through both paths (numpy, and one by
one below SCALAR_BELOW)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, seed, settings
from hypothesis import strategies as st

from gpsnav.guidance.dubins import dubins_length_m, dubins_path_free_course
from gpsnav.guidance.dubins_batch import (
    CHUNK,
    SCALAR_BELOW,
    fixed_lengths_groups_m,
    fixed_lengths_m,
    free_lengths_m,
)

TOL_M = 1e-9

coord = st.floats(-300.0, 300.0, allow_nan=False)
course = st.floats(-400.0, 400.0, allow_nan=False)
radius = st.floats(5.0, 80.0)
Pose = tuple[float, float, float]


def _u(course_deg: float) -> tuple[float, float]:
    c = math.radians(course_deg)
    return math.sin(c), math.cos(c)


def _centre(p: Pose, turn: int, r: float) -> tuple[float, float]:
    ue, un = _u(p[2] + 90.0 * turn)
    return p[0] + r * ue, p[1] + r * un


def _pose_on(centre: tuple[float, float], turn: int, course_deg: float, r: float) -> Pose:
    """The pose on course_deg whose ``turn`` circle has this centre."""
    ue, un = _u(course_deg + 90.0 * turn)
    return centre[0] - r * ue, centre[1] - r * un, course_deg


@st.composite
def pairs(draw: st.DrawFn) -> tuple[Pose, Pose, float]:
    """A start and a goal pose (m, deg) and a radius (m), often degenerate."""
    r = draw(radius)
    p0 = (draw(coord), draw(coord), draw(course))
    c1 = draw(course)
    kinds = ["any", "same", "2r", "4r", "hair", "near 2r", "near 4r", "below 2r", "above 4r"]
    kind = draw(st.sampled_from(kinds))
    s1, s2 = draw(st.sampled_from([1, -1])), draw(st.sampled_from([1, -1]))
    theta = draw(st.floats(0.0, 360.0))
    ce, cn = _centre(p0, s1, r)
    d = {
        "below 2r": 2.0 * r * draw(st.floats(0.98, 1.0)),
        "above 4r": 4.0 * r * draw(st.floats(1.0, 1.02)),
        "2r": 2.0 * r,
        "4r": 4.0 * r,
        "near 2r": 2.0 * r * (1 + 1e-12),
        "near 4r": 4.0 * r * (1 - 1e-12),
    }
    if kind == "any":
        p1 = (draw(coord), draw(coord), c1)
    elif kind == "same":  # the goal's circle is the start's
        p1 = _pose_on((ce, cn), s1, c1, r)
    elif kind == "hair":  # straight ahead, the arrival course a hair off
        dist = draw(st.floats(0.0, 400.0))
        ue, un = _u(p0[2])
        p1 = (
            p0[0] + dist * ue,
            p0[1] + dist * un,
            p0[2] + draw(st.sampled_from([-1e-9, 0.0, 1e-9])),
        )
    else:  # the goal's circle 2r or 4r from the start's
        te, tn = _u(theta)
        p1 = _pose_on((ce + d[kind] * te, cn + d[kind] * tn), s2, c1, r)
    return p0, p1, r


@st.composite
def free_pairs(draw: st.DrawFn) -> tuple[Pose, tuple[float, float], float]:
    """A start pose, a goal point (m) and a radius (m): often on a turn circle, 3r from it,
    at the start, or dead ahead."""
    r = draw(radius)
    p0 = (draw(coord), draw(coord), draw(course))
    kind = draw(st.sampled_from(["any", "on", "3r", "start", "ahead"]))
    theta = draw(st.floats(0.0, 360.0))
    ce, cn = _centre(p0, draw(st.sampled_from([1, -1])), r)
    te, tn = _u(theta)
    if kind == "any":
        goal = (draw(coord), draw(coord))
    elif kind in ("on", "3r"):
        k = 1.0 if kind == "on" else 3.0
        goal = (ce + k * r * te, cn + k * r * tn)
    elif kind == "start":
        goal = (p0[0], p0[1])
    else:
        ue, un = _u(p0[2] + draw(st.sampled_from([-1e-9, 0.0, 1e-9])))
        dist = draw(st.floats(0.0, 400.0))
        goal = (p0[0] + dist * ue, p0[1] + dist * un)
    return p0, goal, r


def _check_fixed(batch: list[tuple[Pose, Pose, float]], r: float) -> None:
    p0, p1 = np.array([b[0] for b in batch]), np.array([b[1] for b in batch])
    got = fixed_lengths_m(*p0.T, *p1.T, r)
    want = [
        dubins_length_m(*a, *b[:2], b[2], r) for a, b in zip(p0.tolist(), p1.tolist(), strict=True)
    ]
    assert np.max(np.abs(got - want)) < TOL_M, (got - want, batch)


@seed(20261225)
@settings(max_examples=300, deadline=None)
@given(st.lists(pairs(), min_size=1, max_size=40))
def test_fixed_lengths_equal_the_scalar_ones(batch: list[tuple[Pose, Pose, float]]) -> None:
    r = batch[0][2]  # one radius a batch; the degenerate poses were built for their own
    rebuilt = [b for b in batch if b[2] == r] or batch[:1]
    _check_fixed(rebuilt * max(1, SCALAR_BELOW // len(rebuilt) + 1), r)  # numpy, every word
    far = ((0.0, 0.0, 0.0), (5000.0, 5000.0, 90.0), r)  # no CCC word: those computed apart
    _check_fixed(rebuilt + [far] * max(SCALAR_BELOW, 3 * len(rebuilt)), r)
    _check_fixed(rebuilt[: SCALAR_BELOW - 1], r)  # one by one


@seed(20261225)
@settings(max_examples=300, deadline=None)
@given(st.lists(free_pairs(), min_size=1, max_size=40))
def test_free_lengths_equal_the_scalar_ones(
    batch: list[tuple[Pose, tuple[float, float], float]],
) -> None:
    r = batch[0][2]
    for part in (batch * (SCALAR_BELOW // len(batch) + 1), batch[: SCALAR_BELOW - 1]):
        p0, goal = np.array([b[0] for b in part]), np.array([b[1] for b in part])
        got = free_lengths_m(*p0.T, *goal.T, r)
        want = [
            dubins_path_free_course(*a, *g, r)[0]
            for a, g in zip(p0.tolist(), goal.tolist(), strict=True)
        ]
        assert np.max(np.abs(got - want)) < TOL_M, (got - want, part)


def test_lengths_broadcast_start_courses_against_goal_courses() -> None:
    # a leg's matrix: 36 start courses at the origin × 36 arrival courses at (40, 30)
    grid = np.arange(36) * 10.0
    matrix = fixed_lengths_m(0.0, 0.0, grid[:, None], 40.0, 30.0, grid[None, :], 27.0)
    assert matrix.shape == (36, 36)
    for i, j in ((0, 0), (3, 17), (35, 20), (18, 18)):
        assert abs(matrix[i, j] - dubins_length_m(0, 0, grid[i], 40, 30, grid[j], 27.0)) < TOL_M


def test_groups_are_their_own_batches_computed_together() -> None:
    grid = np.arange(36) * 10.0
    groups = [
        (0.0, 0.0, grid[:, None], 40.0, 30.0, grid[None, :]),
        (5.0, -3.0, 20.0, np.array([1.0, 2.0]), 0.0, 90.0),
        (0.0, 0.0, 0.0, 0.0, 50.0, 0.0),
    ]
    outs = fixed_lengths_groups_m(groups, 27.0)
    assert [o.shape for o in outs] == [(36, 36), (2,), ()]
    for group, out in zip(groups, outs, strict=True):
        assert np.max(np.abs(out - fixed_lengths_m(*group, 27.0))) < TOL_M
    assert abs(float(outs[2]) - 50.0) < TOL_M  # straight ahead


def test_a_batch_larger_than_a_chunk_is_the_same_in_chunks() -> None:
    # five legs' matrices (6 480 lengths, over CHUNK): computed in chunks of legs
    grid = np.arange(36) * 10.0
    legs = np.array([(40.0, 30.0), (-80.0, 10.0), (5.0, -200.0), (0.0, 54.0), (300.0, 1.0)])
    assert legs.shape[0] * 36 * 36 > CHUNK
    tensor = fixed_lengths_m(
        0.0, 0.0, grid[None, :, None], legs[:, 0, None, None], legs[:, 1, None, None],
        grid[None, None, :], 27.0,
    )  # fmt: skip
    assert tensor.shape == (5, 36, 36)
    for leg, (e, n) in enumerate(legs.tolist()):
        one = fixed_lengths_m(0.0, 0.0, grid[:, None], e, n, grid[None, :], 27.0)
        assert np.max(np.abs(tensor[leg] - one)) < TOL_M
        for i, j in ((0, 0), (7, 29), (35, 35)):
            assert abs(one[i, j] - dubins_length_m(0, 0, grid[i], e, n, grid[j], 27.0)) < TOL_M
