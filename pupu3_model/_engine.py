"""The one implementation of the paper's kinematics and virtual-work recursion.

Every function here works on vectors given as their three components, each component either a
Python float (one sample: the FMU's path, where numpy's per-call overhead would dominate) or a
numpy array (many samples at once: the leg constants are then arrays of shape (3, 1), one row
per leg, and the platform motion arrays of shape (N,), so every quantity is (3, N)). Only
``+ - * /`` and the ``sqrt`` passed in are used, so both cases run the same lines.

Each leg is computed in its own frame (base axes turned by alpha_i about z0; z stays z0, down),
where all three legs have leg A's constants; only the vectors that the legs share (the platform
motion in, the mapped forces out) are turned. The paper writes each vector in its body's frame
and carries the rotation matrices a_{k,k-1} of eq. (2) through eqs. (12) and (20)-(22); in one
frame per leg those rotations are identities, which is what makes this form short. The
correspondence is named equation by equation.
"""

from __future__ import annotations

from typing import Any, NamedTuple

Number = Any  # float, or numpy array broadcastable with the leg constants


class LegConstants(NamedTuple):
    """Constants of the legs, in a leg's own frame (leg A's axes rotated by alpha_i about z0).

    In that frame every leg has the same constants, and those of leg A have zeros that the
    code below drops: A0 = (l0, 0, 0), z1 = (z1x, 0, z1z), z2 = (z2x, 0, z2z), G->A5 = (rpx, rpy, 0).
    ``cos_a, sin_a`` rotate between the leg's frame and the base frame: floats for one leg, or
    (3, 1) arrays for the three legs at once.
    """

    cos_a: Number
    sin_a: Number
    l0: float
    z1x: float
    z1z: float
    z2x: float
    z2z: float
    rpx: float
    rpy: float
    l2sq: float


class LegMotion(NamedTuple):
    """Inverse geometry, velocities and accelerations of one leg (or of the three, stacked).

    ``disc`` is the discriminant of the inverse geometry (negative: out of the workspace),
    ``cond`` the Frobenius condition number of Q_i (eq. 6); ``s = lambda - l1`` places the nut,
    ``r`` is A1 -> A4 (= l2 w), all vectors in the leg's frame; ``q1..q3`` are the rows of
    Q_i^-1, ``omega3``/``alpha3`` the leg
    rod's angular velocity and acceleration [rad/s, rad/s^2].
    """

    disc: Number
    cond: Number
    s: Number
    lam_dot: Number
    lam_ddot: Number
    phi21_dot: Number
    phi32_dot: Number
    phi21_ddot: Number
    phi32_ddot: Number
    rx: Number
    ry: Number
    rz: Number
    z3x: Number
    z3y: Number
    z3z: Number
    q1x: Number
    q1y: Number
    q1z: Number
    q2x: Number
    q2y: Number
    q2z: Number
    q3x: Number
    q3y: Number
    q3z: Number
    om3x: Number
    om3y: Number
    om3z: Number
    al3x: Number
    al3y: Number
    al3z: Number
    ac3x: Number
    ac3y: Number
    ac3z: Number
    ax: Number  # platform acceleration in the leg's frame (z is the base's)
    ay: Number


def leg_motion(c: LegConstants, pos: tuple, vel: tuple, acc: tuple, sqrt) -> tuple:
    """Inverse geometry, eqs. (6)-(7) and (10)-(11) for one leg (or three stacked).

    ``pos, vel, acc`` are the base-frame components of the position, velocity and acceleration
    of G [m, m/s, m/s^2]. Returns the fields of :class:`LegMotion` as a plain tuple, every
    vector in the leg's frame. ``sqrt``
    must fail loudly (math.sqrt) or give NaN (numpy.sqrt) on a negative discriminant; the
    caller turns that into a WorkspaceError.
    """
    ca, sa, l0, z1x, z1z, z2x, z2z, rpx, rpy, l2sq = c
    # platform motion in the leg's frame: R_i^T applied to base components
    px, py, pz = pos
    vx0, vy0, vz = vel
    ax0, ay0, az = acc
    vx, vy = ca * vx0 + sa * vy0, ca * vy0 - sa * vx0
    ax, ay = ca * ax0 + sa * ay0, ca * ay0 - sa * ax0
    # inverse geometry: d = A5 - A0, lambda - l1 = d.z1 + sqrt((d.z1)^2 - |d|^2 + l2^2)
    dx = ca * px + sa * py + rpx - l0
    dy = ca * py - sa * px + rpy
    dz = pz
    d_z1 = dx * z1x + dz * z1z
    disc = d_z1 * d_z1 - (dx * dx + dy * dy + dz * dz) + l2sq
    s = d_z1 + sqrt(disc)
    # r = A5 - A1 = l2 w (the paper's r_43)
    rx = dx - s * z1x
    ry = dy
    rz = dz - s * z1z
    # z3 = (w x z2) / |w x z2|, the second axis of U-joint 1
    nx = ry * z2z
    ny = rz * z2x - rx * z2z
    nz = -ry * z2x
    n_norm = sqrt(nx * nx + ny * ny + nz * nz)
    inv_n = 1.0 / n_norm
    z3x = nx * inv_n
    z3y = ny * inv_n
    z3z = nz * inv_n
    # Q_i = [z1, z2 x r, z3 x r] (eq. 7), and z2 x r = -|n| z3. By cofactors its inverse has the
    # rows r / (z1.r), (z3 x r) x z1 / (|n| z1.r), (z3 x z1) / (z1.r).
    c3x = z3y * rz - z3z * ry
    c3y = z3z * rx - z3x * rz
    c3z = z3x * ry - z3y * rx
    inv_zr = 1.0 / (z1x * rx + z1z * rz)
    q1x, q1y, q1z = rx * inv_zr, ry * inv_zr, rz * inv_zr
    k = inv_zr * inv_n
    q2x = c3y * z1z * k
    q2y = (c3z * z1x - c3x * z1z) * k
    q2z = -c3y * z1x * k
    q3x = z3y * z1z * inv_zr
    q3y = (z3z * z1x - z3x * z1z) * inv_zr
    q3z = -z3y * z1x * inv_zr
    # Frobenius condition number; |z3 x r|^2 = |r|^2 = l2^2
    cond = sqrt(
        (1.0 + n_norm * n_norm + l2sq)
        * (q1x * q1x + q1y * q1y + q1z * q1z + q2x * q2x + q2y * q2y + q2z * q2z
           + q3x * q3x + q3y * q3y + q3z * q3z)
    )
    # eq. (6): [lambda_dot, phi21_dot, phi32_dot] = Q^-1 P, P = velocity of G
    lam_dot = q1x * vx + q1y * vy + q1z * vz
    w21 = q2x * vx + q2y * vy + q2z * vz
    w32 = q3x * vx + q3y * vy + q3z * vz
    # omega3 = phi21_dot z2 + phi32_dot z3 (eq. 12; the nut does not rotate)
    om3x = w21 * z2x + w32 * z3x
    om3y = w32 * z3y
    om3z = w21 * z2z + w32 * z3z
    # eq. (11): S = a_G - omega3 x (omega3 x r) - phi21_dot phi32_dot (z2 x z3) x r
    ux = om3y * rz - om3z * ry  # u = omega3 x r: velocity of A4 relative to A1
    uy = om3z * rx - om3x * rz
    uz = om3x * ry - om3y * rx
    bx = -z2z * z3y  # b = z2 x z3
    by = z2z * z3x - z2x * z3z
    bz = z2x * z3y
    w2132 = w21 * w32
    sx = ax - (om3y * uz - om3z * uy) - w2132 * (by * rz - bz * ry)
    sy = ay - (om3z * ux - om3x * uz) - w2132 * (bz * rx - bx * rz)
    sz = az - (om3x * uy - om3y * ux) - w2132 * (bx * ry - by * rx)
    # eq. (10): [lambda_ddot, phi21_ddot, phi32_ddot] = Q^-1 S
    lam_ddot = q1x * sx + q1y * sy + q1z * sz
    e21 = q2x * sx + q2y * sy + q2z * sz
    e32 = q3x * sx + q3y * sy + q3z * sz
    # alpha3 = phi21_ddot z2 + phi32_ddot z3 + phi21_dot phi32_dot z2 x z3 (eq. 12)
    al3x = e21 * z2x + e32 * z3x + w2132 * bx
    al3y = e32 * z3y + w2132 * by
    al3z = e21 * z2z + e32 * z3z + w2132 * bz
    # centre of mass of the rod at mid-length: a_c3 = a_1 + alpha3 x r/2 + omega3 x (omega3 x r)/2
    ac3x = lam_ddot * z1x + 0.5 * ((al3y * rz - al3z * ry) + (om3y * uz - om3z * uy))
    ac3y = 0.5 * ((al3z * rx - al3x * rz) + (om3z * ux - om3x * uz))
    ac3z = lam_ddot * z1z + 0.5 * ((al3x * ry - al3y * rx) + (om3x * uy - om3y * ux))
    return (  # a plain tuple in LegMotion's field order: a NamedTuple costs a microsecond here
        disc, cond, s, lam_dot, lam_ddot, w21, w32, e21, e32, rx, ry, rz, z3x, z3y, z3z,
        q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, om3x, om3y, om3z, al3x, al3y, al3z,
        ac3x, ac3y, ac3z, ax, ay,
    )


class Masses(NamedTuple):
    """Masses [kg], gravity [m/s^2], rod length [m] and the body-frame inertia tensors.

    ``j2, j3, j4`` are nested 3 x 3 tuples [kg m^2] in the body's own frame, or None when zero;
    a leg rod whose tensor is the slender rod's ``k (E - w w^T)`` has ``j3 = None`` and
    ``rod_k = k``, which has a shorter exact formula.
    """

    m1: float
    m2: float
    m3: float
    m4: float
    mp: float
    g: float
    l2: float
    j2: tuple | None
    j3: tuple | None
    j4: tuple | None
    rod_k: float | None


def _cross_inertial_moment(J, w21, e21, z2x, z2z, z3x, z3y, z3z, bx, by, bz):
    """I alpha + omega x I omega of a cross rotating about its fixed axis z2 [N m, leg frame].

    The cross's frame is (z2, z3, z2 x z3), so omega = (phi21_dot, 0, 0) and
    alpha = (phi21_ddot, 0, 0) in it: the product needs only the tensor's first column.
    """
    j00, j10, j20 = J[0][0], J[1][0], J[2][0]
    w2 = w21 * w21
    m0 = e21 * j00
    m1 = e21 * j10 - w2 * j20
    m2 = e21 * j20 + w2 * j10
    return m0 * z2x + m1 * z3x + m2 * bx, m1 * z3y + m2 * by, m0 * z2z + m1 * z3z + m2 * bz


def _rod_inertial_moment(J, inv_l2, r, z3, omega, alpha):
    """I alpha + omega x I omega of the leg rod [N m, leg frame], body frame (w, z3, w x z3).

    ``r`` = A1 -> A4, ``z3``, ``omega``, ``alpha`` (the rod's) are component triples.
    """
    ex, ey, ez = r[0] * inv_l2, r[1] * inv_l2, r[2] * inv_l2
    fx, fy, fz = z3
    gx = ey * fz - ez * fy
    gy = ez * fx - ex * fz
    gz = ex * fy - ey * fx
    om3x, om3y, om3z = omega
    al3x, al3y, al3z = alpha
    o0 = om3x * ex + om3y * ey + om3z * ez
    o1 = om3x * fx + om3y * fy + om3z * fz
    o2 = om3x * gx + om3y * gy + om3z * gz
    a0 = al3x * ex + al3y * ey + al3z * ez
    a1 = al3x * fx + al3y * fy + al3z * fz
    a2 = al3x * gx + al3y * gy + al3z * gz
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = J
    h0 = j00 * o0 + j01 * o1 + j02 * o2
    h1 = j10 * o0 + j11 * o1 + j12 * o2
    h2 = j20 * o0 + j21 * o1 + j22 * o2
    b0 = j00 * a0 + j01 * a1 + j02 * a2 + (o1 * h2 - o2 * h1)
    b1 = j10 * a0 + j11 * a1 + j12 * a2 + (o2 * h0 - o0 * h2)
    b2 = j20 * a0 + j21 * a1 + j22 * a2 + (o0 * h1 - o1 * h0)
    return b0 * ex + b1 * fx + b2 * gx, b0 * ey + b1 * fy + b2 * gy, b0 * ez + b1 * fz + b2 * gz


class LegForces(NamedTuple):
    """What the cross-leg step needs of each leg (paper's sign: F = m (a - g), eq. 21).

    ``h`` = [z1.F1, z2.M2, z3.(M3 - M4)] Q_i^-1 is the leg's generalized force mapped to the
    platform, and ``j`` = the first row of Q_i^-1 (a row of the robot's inverse Jacobian), both
    turned to base coordinates; ``t2, t3`` = j.z2, j.z3; ``g2, g3, g4`` = (F2 - h).z2,
    (F3 - h).z3, (F4 - h).z3; ``hz2`` = h.z2 (frame-independent scalars).
    """

    hx: Number
    hy: Number
    hz: Number
    jx: Number
    jy: Number
    jz: Number
    t2: Number
    t3: Number
    g2: Number
    g3: Number
    g4: Number
    hz2: Number


def leg_forces(c: LegConstants, mass: Masses, m: tuple, az: Number) -> tuple:
    """Recursive wrenches of eqs. (20)-(22) and the leg's terms of eqs. (15)-(19).

    ``m`` is the leg's motion (:class:`LegMotion` or its plain tuple), ``az`` the platform's
    acceleration along z0 [m/s^2] (the same in every leg's frame). Returns the fields of
    :class:`LegForces` as a plain tuple.
    """
    (_, _, _, _, lam_ddot, w21, _, e21, _, rx, ry, rz, z3x, z3y, z3z, q1x, q1y, q1z, q2x, q2y, q2z,
     q3x, q3y, q3z, om3x, om3y, om3z, al3x, al3y, al3z, ac3x, ac3y, ac3z, ax, ay) = m
    ca, sa, _, z1x, z1z, z2x, z2z, _, _, _ = c
    m1, m2, m3, m4, _, g, l2, j2, j3, j4, rod_k = mass
    # eq. (21) with eqs. (13)-(14): F_k0 = m_k (a_Ck - g), the paper's -f_in - f*
    a1x, a1z = lam_ddot * z1x, lam_ddot * z1z
    # F4 = F40: cross 4 moves with the platform point A5
    f4x, f4y, f4z = m4 * ax, m4 * ay, m4 * (az - g)
    # F3 = F30 + F4, F2 = F20 + F3, F1 = F10 + F2 (eq. 22; a_{k+1,k} = identity in one frame)
    f30x, f30y, f30z = m3 * ac3x, m3 * ac3y, m3 * (ac3z - g)
    f3x, f3y, f3z = f30x + f4x, f30y + f4y, f30z + f4z
    f2x = m2 * a1x + f3x  # f2y = f3y is not needed: z2 has no y component
    f2z = m2 * (a1z - g) + f3z
    m12 = m1 + m2
    gen_a = (m12 * a1x + f3x) * z1x + (m12 * (a1z - g) + f3z) * z1z  # z1.F1
    # M3 = M30 + M4 + r43 x F4 about A3 (= A1), M30 = (r/2) x F30 + inertial moment of the rod;
    # M2 = M20 + M3 (r32 = 0). Only z2.M2 and z3.(M3 - M4) enter.
    px_ = 0.5 * f30x + f4x
    py_ = 0.5 * f30y + f4y
    pz_ = 0.5 * f30z + f4z
    m3x = ry * pz_ - rz * py_
    m3y = rz * px_ - rx * pz_
    m3z = rx * py_ - ry * px_
    if rod_k is not None:  # I = k (E - w w^T): k (alpha - w (w.alpha)) - k (w.omega) omega x w
        k, inv_l2 = rod_k, 1.0 / l2
        ex, ey, ez = rx * inv_l2, ry * inv_l2, rz * inv_l2
        w_al = al3x * ex + al3y * ey + al3z * ez
        w_om = om3x * ex + om3y * ey + om3z * ez
        m3x += k * (al3x - ex * w_al - w_om * (om3y * ez - om3z * ey))
        m3y += k * (al3y - ey * w_al - w_om * (om3z * ex - om3x * ez))
        m3z += k * (al3z - ez * w_al - w_om * (om3x * ey - om3y * ex))
    elif j3 is not None:
        ix, iy, iz = _rod_inertial_moment(j3, 1.0 / l2, (rx, ry, rz), (z3x, z3y, z3z),
                                          (om3x, om3y, om3z), (al3x, al3y, al3z))
        m3x, m3y, m3z = m3x + ix, m3y + iy, m3z + iz
    gen_c = m3x * z3x + m3y * z3y + m3z * z3z  # z3.(M3 - M4), before M4 is added
    if j2 is not None or j4 is not None:
        bx, by, bz = -z2z * z3y, z2z * z3x - z2x * z3z, z2x * z3y
        for tensor in (j2, j4):
            if tensor is not None:
                ix, iy, iz = _cross_inertial_moment(tensor, w21, e21, z2x, z2z,
                                                    z3x, z3y, z3z, bx, by, bz)
                m3x, m3y, m3z = m3x + ix, m3y + iy, m3z + iz
    gen_b = m3x * z2x + m3z * z2z  # z2.M2
    # h = [a, b, c] Q^-1: the virtual power of the leg per unit platform velocity (eqs. 8-9)
    hx = gen_a * q1x + gen_b * q2x + gen_c * q3x
    hy = gen_a * q1y + gen_b * q2y + gen_c * q3y
    hz = gen_a * q1z + gen_b * q2z + gen_c * q3z
    h_z2 = hx * z2x + hz * z2z
    h_z3 = hx * z3x + hy * z3y + hz * z3z
    t2 = q1x * z2x + q1z * z2z
    t3 = q1x * z3x + q1y * z3y + q1z * z3z
    g2 = f2x * z2x + f2z * z2z - h_z2
    g3 = f3x * z3x + f3y * z3y + f3z * z3z - h_z3
    g4 = f4x * z3x + f4y * z3y + f4z * z3z - h_z3
    return (ca * hx - sa * hy, sa * hx + ca * hy, hz, ca * q1x - sa * q1y, sa * q1x + ca * q1y, q1z,
            t2, t3, g2, g3, g4, h_z2)  # LegForces' field order


def platform_forces(la: tuple, lb: tuple, lc: tuple, mass: Masses, acc: tuple):
    """Eqs. (15)-(19): actuator forces and axial joint forces of the three legs.

    ``la, lb, lc`` are the legs' :class:`LegForces` (or plain tuples). Their ``j`` rows form the
    robot's inverse Jacobian J (lambda_dot = J v_G). The actuator
    forces solve J^T f10 = H, H = sum of the legs' h + m_p (a_G - g): a unit virtual velocity of
    one actuator with the others locked (eq. 9). A joint's axial force follows from a unit
    virtual translation along its axis: f_k = f10 (j.z_k) + (F_k - h).z_k, with F_5 = 0 (eq. 19).

    Returns ``(f10, f21, f32, f43, f54, cond_j_sq)``: each force a list (A, B, C) [N], and the
    square of J's Frobenius condition number.
    """
    ax, ay, az = acc
    mp = mass.mp
    # solve J^T f = H by Cramer: f_i = H.(j_k x j_l) / det
    hax, hay, haz, jax, jay, jaz, ta2, ta3, ga2, ga3, ga4, ha = la
    hbx, hby, hbz, jbx, jby, jbz, tb2, tb3, gb2, gb3, gb4, hb = lb
    hcx, hcy, hcz, jcx, jcy, jcz, tc2, tc3, gc2, gc3, gc4, hc = lc
    hx = hax + hbx + hcx + mp * ax
    hy = hay + hby + hcy + mp * ay
    hz = haz + hbz + hcz + mp * (az - mass.g)
    bcx, bcy, bcz = jby * jcz - jbz * jcy, jbz * jcx - jbx * jcz, jbx * jcy - jby * jcx
    cax, cay, caz = jcy * jaz - jcz * jay, jcz * jax - jcx * jaz, jcx * jay - jcy * jax
    abx, aby, abz = jay * jbz - jaz * jby, jaz * jbx - jax * jbz, jax * jby - jay * jbx
    inv = 1.0 / (jax * bcx + jay * bcy + jaz * bcz)
    fa = (hx * bcx + hy * bcy + hz * bcz) * inv
    fb = (hx * cax + hy * cay + hz * caz) * inv
    fc = (hx * abx + hy * aby + hz * abz) * inv
    norm_j = (jax * jax + jay * jay + jaz * jaz + jbx * jbx + jby * jby + jbz * jbz
              + jcx * jcx + jcy * jcy + jcz * jcz)
    norm_inv = (bcx * bcx + bcy * bcy + bcz * bcz + cax * cax + cay * cay + caz * caz
                + abx * abx + aby * aby + abz * abz) * inv * inv
    f10 = [fa, fb, fc]
    f21 = [fa * ta2 + ga2, fb * tb2 + gb2, fc * tc2 + gc2]
    f32 = [fa * ta3 + ga3, fb * tb3 + gb3, fc * tc3 + gc3]
    # z4 = -z3; z5 = -z2 and F_5 = 0
    f43 = [-(fa * ta3 + ga4), -(fb * tb3 + gb4), -(fc * tc3 + gc4)]
    f54 = [ha - fa * ta2, hb - fb * tb2, hc - fc * tc2]
    return f10, f21, f32, f43, f54, norm_j * norm_inv
