#!/usr/bin/python3
"""NumPy re-statement of the NAVSIM v1.1 steps that tests/engine/eval/test_navsim_parity.cpp pins.

Written from reading NAVSIM v1.1 (navsim/planning/simulation/planner/pdm_planner/...) and
nuplan-devkit; it reproduces what their code computes, quirks included, so that the C++ tests can
hold our numbers against it:

  fit      simulation/batch_lqr_utils.py: _make_banded_difference_matrix as the code builds it
           (the second slice assignment overwrites the +1 band) and
           _fit_initial_velocity_and_acceleration_profile (pinv of A^T A + jerk_penalty R^T R),
           for the braking trajectory of the parity test.
  angle    nuplan/planning/simulation/observation/idm/utils.py get_agent_relative_angle:
           arccos of the unclipped dot product.

Run `/usr/bin/python3 tests/engine/eval/navsim_reference.py` to print the numbers the test embeds.
"""

import numpy as np

DT = 0.1
JERK_PENALTY = 1e-4


def navsim_banded_difference_matrix(rows):
    """The matrix NAVSIM's code returns (not the one its docstring describes)."""
    m = np.zeros((rows, rows + 1))
    eye = np.eye(rows)
    m[:, 1:] = eye
    m[:, :-1] = -eye  # overwrites the +1 entries of every row but the last
    return m


def intended_banded_difference_matrix(rows):
    m = np.zeros((rows, rows + 1))
    for i in range(rows):
        m[i, i], m[i, i + 1] = -1.0, 1.0
    return m


def fit_velocity(poses, banded):
    """Least squares for x = [v0, a_0 .. a_{M-2}] from M displacements of `poses` (N x 3)."""
    disp = np.diff(poses[:, :2], axis=0)  # M x 2
    headings = poses[:-1, 2]
    M = disp.shape[0]
    y = disp.reshape(-1)
    col = np.zeros(2 * M)
    col[0::2] = np.cos(headings)
    col[1::2] = np.sin(headings)
    A = np.repeat(col[:, None] * DT ** 2, M, axis=1)
    A[:, 0] = col * DT
    mask = np.repeat(np.triu(np.ones((M, M), dtype=bool), k=1), 2, axis=0)
    A[mask] = 0.0
    B = banded(M - 2)
    R = np.hstack([np.zeros((M - 2, 1)), B])
    x = np.linalg.pinv(A.T @ A + JERK_PENALTY * (R.T @ R)) @ A.T @ y
    v0, acc = x[0], x[1:]
    vel = v0 + np.concatenate([[0.0], np.cumsum(acc * DT)])
    return vel, acc


def braking_reference_poses():
    """41 reference poses of the test's braking trajectory: 10 m/s braking at 2.5 m/s^2 to a stop at
    t = 4 s, 8 poses at 0.5 s on the x axis, the origin prepended, linear interpolation at 0.1 s."""
    t_knots = np.arange(0, 9) * 0.5
    x_knots = 10.0 * t_knots - 1.25 * t_knots ** 2
    t = np.arange(0, 41) * DT
    x = np.interp(t, t_knots, x_knots)
    return np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)


def relative_angle(ego_xy, ego_heading, agent_xy):
    agent_vector = np.array(agent_xy, dtype=np.float64) - np.array(ego_xy, dtype=np.float64)
    ego_vector = np.array([np.cos(ego_heading), np.sin(ego_heading)])
    with np.errstate(invalid="ignore"):
        dot = np.dot(ego_vector, agent_vector / np.linalg.norm(agent_vector))
        return float(np.arccos(dot)), float(dot)


def main():
    poses = braking_reference_poses()
    vel, acc = fit_velocity(poses, navsim_banded_difference_matrix)
    vel_i, acc_i = fit_velocity(poses, intended_banded_difference_matrix)
    print("// braking: NAVSIM velocity fit, velocity[0..39]")
    print("{" + ", ".join("%.15g" % v for v in vel) + "}")
    print("// braking: intended jerk penalty, velocity[0..39]")
    print("{" + ", ".join("%.15g" % v for v in vel_i) + "}")
    print("// max |NAVSIM - intended| velocity: %.3e" % np.max(np.abs(vel - vel_i)))
    # Heading 0.2 towards (1.5 cos 0.2, 1.5 sin 0.2) (libm's cos / sin, as C++ computes the point):
    # the dot product rounds to 1 + ulp with NumPy's and with libm's cos / sin alike. (At heading
    # pi/4 towards (1.5, 1.5) it does only with NumPy's own cos, which is 1 ulp above libm's there.)
    import math
    for name, ego, h, agent in (("zero distance", (3.0, 4.0), 0.3, (3.0, 4.0)),
                                ("on the heading line 1+ulp", (0.0, 0.0), 0.2,
                                 (1.5 * math.cos(0.2), 1.5 * math.sin(0.2))),
                                ("straight ahead", (0.0, 0.0), 0.0, (2.0, 0.0))):
        ang, dot = relative_angle(ego, h, agent)
        print("// angle %s: dot %r -> %r" % (name, dot, ang))


if __name__ == "__main__":
    main()
