"""The compiled inner part of one control cycle (numba): Eq. (2)–(4), the joint limits, and
the Eq. (1) record scorer.

One control cycle works on 6- and 7-element vectors, where every numpy call costs about a
microsecond of interpreter overhead whatever it computes; the cycle made of some thirty
such calls cost 22–45 µs (bench/README.md). The functions here are the same mathematics
compiled once (``core/compiled.py``: on first use, then loaded from ``__pycache__``),
called once per cycle by :meth:`LearnedTaskSpaceController.step` through
:func:`joint_command`.

They are the only implementation: ``laws.damped_pseudo_inverse``, ``laws.project_null_space``,
``laws.scale_to_max_abs``, ``laws.joint_velocity``, the joint-limit functions of ``limits``
and ``RecordLibrary.closest`` call them, so the tests of those (against independent
calculations) test these too. What a law puts into the cycle (its twist and its reshaping
vector z) is the law's own, in ``laws``; the kernel knows no law. A compiled function calls
compiled functions of this file only (numba's cache would not see a change elsewhere).

Arrays are float64; the functions never allocate Python objects in the loop.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ltsc_control.core.compiled import compiled

FloatArray = npt.NDArray[np.float64]

NEGLIGIBLE_STEP = 1e-15  # rad per cycle: a joint moving less than this never limits α

# Bits of the flags returned by joint_command.
JOINT_LIMIT = 1  # a joint command was clamped to the margin band
VELOCITY_LIMIT = 2  # q̇ was scaled or clipped to the joint velocity limits
NULL_SPACE_LIMIT = 4  # the reshaping term was slowed or stopped at the margin band
NON_FINITE = 8  # the command was not finite: q_cmd = q̂, q̇ = 0


# ----------------------------------------------------------------------------- Eq. (2)


@compiled
def damped_pseudo_inverse(jacobian: FloatArray, damping: float) -> FloatArray:
    """J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹ (Eq. 2), shape (n, m), by a Cholesky factorisation.

    J Jᵀ + λ² I is symmetric positive definite for λ > 0; should rounding make a pivot
    non-positive (λ ≈ 0 at a singularity) the general solver (LU) is used instead.
    """
    m, n = jacobian.shape
    gram = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += jacobian[i, k] * jacobian[j, k]
            gram[i, j] = s
            gram[j, i] = s
        gram[i, i] += damping * damping
    # Cholesky G = L Lᵀ (lower triangle of `factor`).
    factor = np.zeros((m, m))
    for j in range(m):
        s = gram[j, j]
        for k in range(j):
            s -= factor[j, k] * factor[j, k]
        if not s > 0.0:  # also catches NaN
            solution = np.linalg.solve(gram, np.ascontiguousarray(jacobian))
            return np.ascontiguousarray(solution.T).astype(np.float64)
        d = np.sqrt(s)
        factor[j, j] = d
        for i in range(j + 1, m):
            s = gram[i, j]
            for k in range(j):
                s -= factor[i, k] * factor[j, k]
            factor[i, j] = s / d
    # Solve L Lᵀ X = J column by column; the result is Xᵀ (n, m).
    out = np.empty((n, m))
    y = np.empty(m)
    for c in range(n):
        for i in range(m):
            s = jacobian[i, c]
            for k in range(i):
                s -= factor[i, k] * y[k]
            y[i] = s / factor[i, i]
        for i in range(m - 1, -1, -1):
            s = y[i]
            for k in range(i + 1, m):
                s -= factor[k, i] * out[c, k]
            out[c, i] = s / factor[i, i]
    return out


@compiled
def _matvec(matrix: FloatArray, vector: FloatArray) -> FloatArray:
    """matrix @ vector as a plain loop (a new array): no BLAS call for 6 × 7."""
    rows, columns = matrix.shape
    out = np.empty(rows)
    for i in range(rows):
        s = 0.0
        for k in range(columns):
            s += matrix[i, k] * vector[k]
        out[i] = s
    return out


@compiled
def project_null_space(
    jacobian: FloatArray, pseudo_inverse: FloatArray, vector: FloatArray
) -> FloatArray:
    """N z = z − J⁺ (J z) (Eq. 4), without forming N; a new array."""
    m, n = jacobian.shape
    jz = _matvec(jacobian, vector)
    out = np.empty(n)
    for i in range(n):
        s = vector[i]
        for k in range(m):
            s -= pseudo_inverse[i, k] * jz[k]
        out[i] = s
    return out


@compiled
def scale_to_max_abs(vector: FloatArray, limit: float) -> bool:
    """Scale ``vector`` in place, uniformly, so no element exceeds ``limit``; True if scaled."""
    largest = 0.0
    for value in vector:
        if abs(value) > largest or value != value:  # NaN propagates as in numpy's max
            largest = abs(value)
    if largest <= limit:
        return False
    factor = limit / largest
    for i in range(vector.shape[0]):
        vector[i] *= factor
    return True


# ----------------------------------------------------------------------------- joint limits


@compiled
def in_band(q: FloatArray, center: FloatArray, half_width: FloatArray) -> bool:
    """True if every joint of ``q`` is inside centre ± half width (False for NaN)."""
    for i in range(q.shape[0]):  # noqa: SIM110 - numba compiles loops, not all(generator)
        if not abs(q[i] - center[i]) <= half_width[i]:
            return False
    return True


@compiled
def limit_joint_velocity(
    qdot: FloatArray, velocity: FloatArray, inverse_velocity: FloatArray, uniform: bool
) -> bool:
    """|q̇_i| ≤ velocity_i, in place: one factor for all (uniform) or per joint; True if so."""
    ratio = 0.0
    for i in range(qdot.shape[0]):
        r = abs(qdot[i]) * inverse_velocity[i]
        if r > ratio or r != r:
            ratio = r
    if ratio <= 1.0:
        return False
    if uniform:
        factor = 1.0 / ratio
        for i in range(qdot.shape[0]):
            qdot[i] *= factor
    else:
        for i in range(qdot.shape[0]):
            qdot[i] = min(max(qdot[i], -velocity[i]), velocity[i])
    return True


@compiled
def clamp_joint_positions(
    q: FloatArray,
    q_cmd: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    hard_lower: FloatArray,
    hard_upper: FloatArray,
) -> bool:
    """Clamp ``q_cmd`` in place to the band; a joint of q already outside may stay, not go
    further out, and nothing leaves the URDF limits. True if any joint was clamped."""
    clamped = False
    for i in range(q.shape[0]):
        low = min(lower[i], max(q[i], hard_lower[i]))
        high = max(upper[i], min(q[i], hard_upper[i]))
        if q_cmd[i] < low:
            q_cmd[i] = low
            clamped = True
        elif q_cmd[i] > high:
            q_cmd[i] = high
            clamped = True
    return clamped


@compiled
def null_space_limit_scale(
    q: FloatArray,
    qdot: FloatArray,
    cycle_time: float,
    lower: FloatArray,
    upper: FloatArray,
    center: FloatArray,
    half_width: FloatArray,
) -> float:
    """Largest α in [0, 1] with q + Ts·α·q̇ in the band for every joint moving outward."""
    inside = True
    for i in range(q.shape[0]):
        if not abs(q[i] + cycle_time * qdot[i] - center[i]) <= half_width[i]:
            inside = False
            break
    if inside:
        return 1.0
    alpha = np.inf
    for i in range(q.shape[0]):
        step = cycle_time * qdot[i]
        magnitude = abs(step)
        if magnitude > NEGLIGIBLE_STEP:
            room = upper[i] - q[i] if step > 0.0 else q[i] - lower[i]
            alpha = min(alpha, room / magnitude)
    if alpha == np.inf:
        return 1.0
    return min(1.0, max(0.0, alpha))


# ----------------------------------------------------------------------------- one cycle


def pack_bounds(
    lower: FloatArray,
    upper: FloatArray,
    hard_lower: FloatArray,
    hard_upper: FloatArray,
    center: FloatArray,
    half_width: FloatArray,
    velocity: FloatArray,
    inverse_velocity: FloatArray,
) -> FloatArray:
    """The joint bounds as one read-only (8, n) array, the ``bounds`` of :func:`joint_command`
    (rows: band lower, upper, URDF lower, upper (rad), band centre, half width (rad),
    velocity limit (rad/s), its inverse (s/rad)); one argument instead of eight is cheaper
    to pass to compiled code."""
    rows = (lower, upper, hard_lower, hard_upper, center, half_width, velocity, inverse_velocity)
    bounds = np.ascontiguousarray(np.vstack(rows), dtype=np.float64)
    bounds.setflags(write=False)
    return bounds


@compiled
def joint_velocity(
    jacobian: FloatArray,
    twist: FloatArray,
    reshaping: FloatArray,
    has_reshaping: bool,
    damping: float,
    null_space_damping: float,
    qdot_max: float,
) -> tuple[FloatArray, FloatArray]:
    """(J⁺_λ ẋ, s(N z)) with N = I − J⁺_λN J (Eq. 2–4) and s the uniform scaling to
    |q̇_i| ≤ q̇_max; the second is zeros when ``has_reshaping`` is False (z unread).
    See ``laws.joint_velocity``. New arrays."""
    n = jacobian.shape[1]
    pinv = damped_pseudo_inverse(jacobian, damping)
    task = _matvec(pinv, twist)  # J⁺ ẋ (Eq. 2)
    if not has_reshaping:
        return task, np.zeros(n)
    if null_space_damping == damping:
        projector_pinv = pinv
    else:
        projector_pinv = damped_pseudo_inverse(jacobian, null_space_damping)
    reshaped = project_null_space(jacobian, projector_pinv, reshaping)
    scale_to_max_abs(reshaped, qdot_max)
    return task, reshaped


@compiled
def joint_command(
    q: FloatArray,
    jacobian: FloatArray,
    twist: FloatArray,
    reshaping: FloatArray,
    has_reshaping: bool,
    damping: float,
    null_space_damping: float,
    qdot_max: float,
    cycle_time: float,
    bounds: FloatArray,
    uniform_velocity: bool,
) -> tuple[FloatArray, FloatArray, int]:
    """q_cmd and q̇ of one cycle from the twist ẋ and the (unprojected) reshaping vector z
    of the law (``has_reshaping`` False: the naive law, z unread).

    q̇ = J⁺_λ ẋ + α · s(N z) (:func:`joint_velocity`), α the null-space limit; then the
    joint velocity limit, q_cmd = q̂ + Ts q̇ and the clamp to the band (see ``controller``
    for the order). ``bounds`` holds the joint bounds as rows (see :func:`pack_bounds`).
    Returns (q_cmd, q̇, flags) with the bits JOINT_LIMIT, VELOCITY_LIMIT,
    NULL_SPACE_LIMIT, NON_FINITE; a non-finite result gives q_cmd = q̂, q̇ = 0.
    """
    lower, upper, hard_lower, hard_upper = bounds[0], bounds[1], bounds[2], bounds[3]
    center, half_width, velocity, inverse_velocity = bounds[4], bounds[5], bounds[6], bounds[7]
    n = q.shape[0]
    m = twist.shape[0]
    task, reshaped = joint_velocity(
        jacobian, twist, reshaping, has_reshaping, damping, null_space_damping, qdot_max
    )
    flags = 0
    qdot = task + reshaped
    q_cmd = q + cycle_time * qdot
    if in_band(q_cmd, center, half_width):  # the usual case: no position limit can act
        if limit_joint_velocity(qdot, velocity, inverse_velocity, uniform_velocity):
            flags |= VELOCITY_LIMIT  # a shorter step along the same segment stays in the band
            q_cmd = q + cycle_time * qdot
    else:
        if has_reshaping:  # reshaping stops at the margin band instead of being clamped
            alpha = null_space_limit_scale(
                q + cycle_time * task, reshaped, cycle_time, lower, upper, center, half_width
            )
            if alpha < 1.0:
                flags |= NULL_SPACE_LIMIT
                qdot = task + alpha * reshaped
        if limit_joint_velocity(qdot, velocity, inverse_velocity, uniform_velocity):
            flags |= VELOCITY_LIMIT
        q_cmd = q + cycle_time * qdot
        if clamp_joint_positions(q, q_cmd, lower, upper, hard_lower, hard_upper):
            flags |= JOINT_LIMIT
            qdot = (q_cmd - q) / cycle_time
    finite = True
    for i in range(n):
        if not (np.isfinite(q_cmd[i]) and np.isfinite(qdot[i])):
            finite = False
    for k in range(m):
        if not np.isfinite(twist[k]):
            finite = False
    if not finite:  # never emit NaN/inf
        return q.copy(), np.zeros(n), flags | NON_FINITE
    return q_cmd, qdot, flags


# ----------------------------------------------------------------------------- Eq. (1)


@compiled
def _record_score(
    positions: FloatArray,
    rotations: FloatArray,
    i: int,
    position: FloatArray,
    rotation: FloatArray,
    position_weight: float,
    rotation_weight: float,
) -> float:
    """d_pos · position_weight + d_rot · rotation_weight of record ``i`` (Eq. 1 metrics).

    The same operations in the same order for every row: identical poses score the same,
    bit for bit, wherever they sit. d_rot = ||I − R_iᵀ R||_F = √(2 (3 − flat(R_i)·flat(R))).
    """
    dx = positions[i, 0] - position[0]
    dy = positions[i, 1] - position[1]
    dz = positions[i, 2] - position[2]
    trace = 0.0
    for k in range(9):
        trace += rotations[i, k] * rotation[k]
    d_pos = math.sqrt(dx * dx + dy * dy + dz * dz)
    d_rot = math.sqrt(max(6.0 - 2.0 * trace, 0.0))  # rounding can make a tiny square negative
    return position_weight * d_pos + rotation_weight * d_rot


@compiled
def closest_record(
    positions: FloatArray,
    rotations: FloatArray,
    count: int,
    position: FloatArray,
    rotation: FloatArray,
    position_weight: float,
    rotation_weight: float,
) -> tuple[int, float]:
    """(index, score) of the smallest score (see ``_record_score``) over the first ``count``
    rows: a linear scan, ties to the lowest index; (-1, inf) if count is 0 or the query
    pose is not finite (no score is compared then).

    positions (n, 3) m; rotations (n, 9) row-major flattened rotation matrices.
    """
    best = -1
    best_score = np.inf
    for k in range(3):
        if not np.isfinite(position[k]):
            return best, best_score
    for k in range(9):
        if not np.isfinite(rotation[k]):
            return best, best_score
    for i in range(count):
        score = _record_score(
            positions, rotations, i, position, rotation, position_weight, rotation_weight
        )
        if score < best_score:
            best_score = score
            best = i
    return best, best_score


@compiled
def closest_among(
    positions: FloatArray,
    rotations: FloatArray,
    rows: npt.NDArray[np.int64],
    position: FloatArray,
    rotation: FloatArray,
    position_weight: float,
    rotation_weight: float,
) -> tuple[int, float]:
    """:func:`closest_record` over the given ``rows`` only (any order): the lowest row
    index among the smallest scores, and that score; (-1, inf) if rows is empty."""
    best = -1
    best_score = np.inf
    for j in range(rows.shape[0]):
        i = rows[j]
        score = _record_score(
            positions, rotations, i, position, rotation, position_weight, rotation_weight
        )
        if score < best_score or (score == best_score and i < best):
            best_score = score
            best = i
    return best, best_score
