"""Contact bookkeeping per world from the solver's contact list: per-foot contact forces, the airborne mask,
ground contact of the other robot parts (and of those that mean a fall), and robot-gate contact."""

import warp as wp

# What a collision shape is, from the contact kernels' point of view (the scene builder fills shape_kind).
SHAPE_OTHER = 0
SHAPE_GROUND = 1
SHAPE_GATE = 2
SHAPE_TRUNK = 3
SHAPE_HIP = 4
SHAPE_THIGH = 5
SHAPE_CALF = 6
SHAPE_FOOT = 7

AIR_FORCE_THRESHOLD = 1.0  # N: a foot is airborne below this contact force (SPEC m_air)


@wp.func
def _is_fall_kind(kind: int) -> bool:
    return kind == SHAPE_TRUNK or kind == SHAPE_HIP or kind == SHAPE_THIGH


@wp.func
def _is_robot_kind(kind: int) -> bool:
    return kind >= SHAPE_TRUNK


@wp.kernel
def accumulate_contacts(
    contact_count: wp.array(dtype=int),
    shape0: wp.array(dtype=int),
    shape1: wp.array(dtype=int),
    contact_f: wp.array(dtype=wp.spatial_vector),
    shape_kind: wp.array(dtype=int),
    shape_foot: wp.array(dtype=int),
    shape_world: wp.array(dtype=int),
    force_threshold: float,
    foot_force: wp.array2d(dtype=wp.vec3),
    body_ground_contact: wp.array(dtype=int),
    fall_contact: wp.array(dtype=int),
    gate_contact_points: wp.array(dtype=int),
):
    """One thread per contact point; per-world outputs must be zeroed before (see clear_contacts)."""
    c = wp.tid()
    if c >= contact_count[0]:
        return
    a = shape0[c]
    b = shape1[c]
    if a < 0 or b < 0:
        return
    ka = shape_kind[a]
    kb = shape_kind[b]
    robot = a
    other_kind = kb
    if not _is_robot_kind(ka):
        robot = b
        other_kind = ka
    robot_kind = shape_kind[robot]
    if not _is_robot_kind(robot_kind) or _is_robot_kind(other_kind):
        return
    f = wp.spatial_top(contact_f[c])
    w = shape_world[robot]
    if other_kind == SHAPE_GATE:
        if wp.length(f) > 0.0:
            wp.atomic_add(gate_contact_points, w, 1)
        return
    if other_kind != SHAPE_GROUND:
        return
    if robot_kind == SHAPE_FOOT:
        wp.atomic_add(foot_force, w, shape_foot[robot], f)
    elif wp.length(f) > force_threshold:
        wp.atomic_max(body_ground_contact, w, 1)
        if _is_fall_kind(robot_kind):
            wp.atomic_max(fall_contact, w, 1)


@wp.kernel
def clear_contacts(
    foot_force: wp.array2d(dtype=wp.vec3),
    body_ground_contact: wp.array(dtype=int),
    fall_contact: wp.array(dtype=int),
    gate_contact_points: wp.array(dtype=int),
):
    w = wp.tid()
    for k in range(4):
        foot_force[w, k] = wp.vec3(0.0)
    body_ground_contact[w] = 0
    fall_contact[w] = 0
    gate_contact_points[w] = 0


@wp.kernel
def foot_contact_state(
    foot_force: wp.array2d(dtype=wp.vec3),
    body_ground_contact: wp.array(dtype=int),
    threshold: float,
    foot_force_norm: wp.array2d(dtype=float),
    foot_contact: wp.array2d(dtype=float),
    all_feet_air: wp.array(dtype=float),
):
    """m_air = 1 only when every foot's contact force is below the threshold (SPEC) and no other part of the robot
    rests on the ground (ours: without it, kneeling on the calves with the feet up earned the air reward)."""
    w = wp.tid()
    air = float(1.0)
    if body_ground_contact[w] != 0:
        air = 0.0
    for k in range(4):
        n = wp.length(foot_force[w, k])
        foot_force_norm[w, k] = n
        if n < threshold:
            foot_contact[w, k] = 0.0
        else:
            foot_contact[w, k] = 1.0
            air = 0.0
    all_feet_air[w] = air
