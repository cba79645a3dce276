"""Time-optimal parameterization side by side with toppra (PyPI) on the same paths and limits:
the same clamped cubic spline through the waypoints, the same grid, the same (interpolation)
discretization of the constraints."""
import numpy as np
import pytest
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

import cage


def random_path(seed, n, dof):
    rng = np.random.default_rng(seed)
    way = np.cumsum(rng.uniform(-0.3, 0.3, (n, dof)), axis=0)
    ss = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(way, axis=0), axis=1))]
    v = rng.uniform(0.8, 2.0, dof)
    a = rng.uniform(1.5, 5.0, dof)
    return way, ss, v, a


def toppra_trajectory(way, ss, v, a, intervals):
    path = ta.SplineInterpolator(ss, way, bc_type="clamped")
    pv = constraint.JointVelocityConstraint(np.c_[-v, v])
    pa = constraint.JointAccelerationConstraint(
        np.c_[-a, a], discretization_scheme=constraint.DiscretizationType.Interpolation)
    grid = np.linspace(0.0, ss[-1], intervals + 1)
    inst = algo.TOPPRA([pv, pa], path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    return inst.compute_trajectory(0, 0)


@pytest.mark.parametrize("seed,n,dof", [(0, 20, 6), (1, 50, 7), (2, 200, 7), (3, 8, 6), (4, 100, 6)])
def test_durations_match_toppra_and_limits_hold(seed, n, dof):
    way, ss, v, a = random_path(seed, n, dof)
    intervals = 400
    ours = cage.time_parameterize(way, v, a, ss=ss, intervals=intervals, period=0.004)
    traj = toppra_trajectory(way, ss, v, a, intervals)
    theirs = traj.duration
    assert abs(ours["duration"] - theirs) <= 0.03 * theirs, (ours["duration"], theirs)
    # Velocities within the limits at every 4 ms sample; accelerations exceed them between
    # grid points exactly as much as toppra's own trajectory does (the constraints are
    # enforced at the grid points; see the note on adaptive grids).
    ts = np.arange(0.0, theirs, 0.004)
    their_a = (np.abs(traj(ts, 2)) / a).max()
    their_v = (np.abs(traj(ts, 1)) / v).max()
    assert (np.abs(ours["qd"]) / v).max() <= max(1.0, their_v) + 1e-3
    assert (np.abs(ours["qdd"]) / a).max() <= their_a * 1.01 + 1e-6
    # From rest to rest, through the waypoints.
    np.testing.assert_allclose(ours["q"][0], way[0], atol=1e-12)
    np.testing.assert_allclose(ours["q"][-1], way[-1], atol=1e-9)
    assert np.all(np.abs(ours["qd"][0]) < 1e-9) and np.all(np.abs(ours["qd"][-1]) < 1e-6)
    print(f"seed {seed}: {n} waypoints, {dof} joints: cage {ours['duration']:.4f} s, "
          f"toppra {theirs:.4f} s ({100 * (ours['duration'] / theirs - 1):+.4f}%); "
          f"acceleration peak {(np.abs(ours['qdd']) / a).max():.3f} vs {their_a:.3f} of the limit")


def test_bad_limits_are_refused():
    way = np.array([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(cage.InvalidValueError, match="velocity"):
        cage.time_parameterize(way, [0.0, 1.0], [1.0, 1.0])
    with pytest.raises(cage.InvalidValueError, match="expected 2"):
        cage.time_parameterize(way, [1.0], [1.0])
    with pytest.raises(cage.InvalidValueError, match="two distinct waypoints"):
        cage.time_parameterize(np.zeros((3, 2)), [1.0, 1.0], [1.0, 1.0])
