# Serial-chain kinematics, the damped-least-squares reference update and the physics step of the
# Cartesian controller (equations in _controller.py), as inline nogil functions on one C struct.
# _controller_kernels.pyx owns the struct (ControllerKernel); _env_kernel.pyx reaches the same
# struct through its address, so both kernels share the references, targets and data pointers.

from libc.math cimport cos, fabs, isfinite, sin, sqrt

from _kernel_status cimport FLAG_DIVERGED, FLAG_JOINT_LIMIT
from _mujoco_data cimport (
    mj_step_fn,
    mjData,
    mjModel,
    mjWARN_BADQACC,
    mjWARN_BADQPOS,
    mjWARN_BADQVEL,
)
from _pose_math cimport axis_rot, cholesky_solve6, mat2quat, mat_mul3, mat_vec3
from _quaternion cimport q_error, q_exp, q_mul

cdef enum:
    MAXARM = 2
    MAXJ = 8
    MAXL = 24


ctypedef struct Chain:
    int narm
    int nlink[MAXARM]
    int nj[MAXARM]
    double link_pos[MAXARM][MAXL][3]
    double link_rot[MAXARM][MAXL][9]
    int link_jnt[MAXARM][MAXL]
    int link_perm[MAXARM][MAXL][3]  # signed permutation: column j = sign * column perm
    double link_sign[MAXARM][MAXL][3]
    bint link_is_perm[MAXARM][MAXL]
    double jnt_anchor[MAXARM][MAXJ][3]
    double jnt_axis[MAXARM][MAXJ][3]
    double jnt_ref[MAXARM][MAXJ]
    bint jnt_zaxis[MAXARM][MAXJ]
    bint jnt_anchored[MAXARM][MAXJ]
    double base_pos[MAXARM][3]
    double base_rot[MAXARM][9]
    double site_pos[MAXARM][3]
    double site_rot[MAXARM][9]
    double q[MAXARM][MAXJ]       # joint reference q_ref
    double qd[MAXARM][MAXJ]      # its velocity over the last physics step
    double qrest[MAXARM][MAXJ]
    double qlo[MAXARM][MAXJ]     # reference bounds: joint range shrunk by limit_margin
    double qhi[MAXARM][MAXJ]
    double vmax[MAXARM][MAXJ]
    double amax[MAXARM][MAXJ]    # reference acceleration (rad/s^2) and jerk (rad/s^3) limits
    double jmax[MAXARM][MAXJ]
    double qdd[MAXARM][MAXJ]     # reference acceleration over the last physics step
    double acc_peak[MAXARM][MAXJ]   # since reset: max |reference acceleration| ...
    double jerk_peak[MAXARM][MAXJ]  # ... max |reference jerk| ...
    double meas_peak[MAXARM][MAXJ]  # ... and max |measured acceleration| (delta qvel / dt)
    double kvkp[MAXARM][MAXJ]
    int qpos_adr[MAXARM][MAXJ]
    int dof_adr[MAXARM][MAXJ]
    int act_id[MAXARM][MAXJ]
    int grip_act[MAXARM]
    double tgt_pos[MAXARM][3]
    double tgt_quat[MAXARM][4]
    double manip[MAXARM]
    int saturated                # FLAG_JOINT_LIMIT once a reference was held at a bound
    double gain, damping, ns_gain, dt
    int warn_sum
    const mjModel* m
    mjData* d
    mj_step_fn step_fn


cdef inline void chain_fk(const Chain* c, int a, const double* qv, double* p, double* R,
                          double* axes, double* anchors) noexcept nogil:
    """TCP position p and rotation R (row-major) at joints qv; joint axes/anchors if not NULL."""
    cdef double Rtmp[9]
    cdef double Rj[9]
    cdef double v[3]
    cdef double cs, sn, x0, x1
    cdef int i, j, k
    for k in range(3):
        p[k] = c.base_pos[a][k]
    for k in range(9):
        R[k] = c.base_rot[a][k]
    for i in range(c.nlink[a]):
        mat_vec3(R, &c.link_pos[a][i][0], v)
        p[0] += v[0]; p[1] += v[1]; p[2] += v[2]
        if c.link_is_perm[a][i]:
            for k in range(3):
                Rtmp[3 * k] = c.link_sign[a][i][0] * R[3 * k + c.link_perm[a][i][0]]
                Rtmp[3 * k + 1] = c.link_sign[a][i][1] * R[3 * k + c.link_perm[a][i][1]]
                Rtmp[3 * k + 2] = c.link_sign[a][i][2] * R[3 * k + c.link_perm[a][i][2]]
        else:
            mat_mul3(R, &c.link_rot[a][i][0], Rtmp)
        for k in range(9):
            R[k] = Rtmp[k]
        j = c.link_jnt[a][i]
        if j >= 0:
            mat_vec3(R, &c.jnt_anchor[a][j][0], v)
            v[0] += p[0]; v[1] += p[1]; v[2] += p[2]
            if anchors != NULL:
                anchors[3 * j] = v[0]; anchors[3 * j + 1] = v[1]; anchors[3 * j + 2] = v[2]
                mat_vec3(R, &c.jnt_axis[a][j][0], &axes[3 * j])
            if c.jnt_zaxis[a][j]:
                # R <- R RotZ(t): only the first two columns change
                cs = cos(qv[j] - c.jnt_ref[a][j]); sn = sin(qv[j] - c.jnt_ref[a][j])
                for k in range(3):
                    x0 = R[3 * k]; x1 = R[3 * k + 1]
                    R[3 * k] = cs * x0 + sn * x1
                    R[3 * k + 1] = cs * x1 - sn * x0
            else:
                axis_rot(&c.jnt_axis[a][j][0], qv[j] - c.jnt_ref[a][j], Rj)
                mat_mul3(R, Rj, Rtmp)
                for k in range(9):
                    R[k] = Rtmp[k]
            if c.jnt_anchored[a][j]:
                mat_vec3(R, &c.jnt_anchor[a][j][0], Rj)
                p[0] = v[0] - Rj[0]; p[1] = v[1] - Rj[1]; p[2] = v[2] - Rj[2]
    mat_vec3(R, &c.site_pos[a][0], v)
    p[0] += v[0]; p[1] += v[1]; p[2] += v[2]
    mat_mul3(R, &c.site_rot[a][0], Rtmp)
    for k in range(9):
        R[k] = Rtmp[k]


cdef inline void chain_jac(const Chain* c, int a, const double* p, const double* axes,
                           const double* anchors, double* J) noexcept nogil:
    """J is 6 x nj row-major (linear rows 0-2, angular rows 3-5)."""
    cdef int j, n = c.nj[a]
    cdef double rx, ry, rz
    for j in range(n):
        rx = p[0] - anchors[3 * j]; ry = p[1] - anchors[3 * j + 1]
        rz = p[2] - anchors[3 * j + 2]
        J[j] = axes[3 * j + 1] * rz - axes[3 * j + 2] * ry
        J[n + j] = axes[3 * j + 2] * rx - axes[3 * j] * rz
        J[2 * n + j] = axes[3 * j] * ry - axes[3 * j + 1] * rx
        J[3 * n + j] = axes[3 * j]
        J[4 * n + j] = axes[3 * j + 1]
        J[5 * n + j] = axes[3 * j + 2]


cdef inline void chain_update(Chain* c, int a, const double* pd, const double* quatd,
                              const double* vd) noexcept nogil:
    """One DLS update of arm a's reference towards (pd, quatd) with feed-forward twist vd."""
    cdef double p[3]
    cdef double R[9]
    cdef double quat[4]
    cdef double axes[3 * MAXJ]
    cdef double anchors[3 * MAXJ]
    cdef double J[6 * MAXJ]
    cdef double A[36]
    cdef double r[6]
    cdef double eo[3]
    cdef double z[MAXJ]
    cdef double qdot[MAXJ]
    cdef int i, j, k, n = c.nj[a]
    cdef double s, scale, qn, det, acc
    chain_fk(c, a, &c.q[a][0], p, R, axes, anchors)
    chain_jac(c, a, p, axes, anchors, J)
    mat2quat(R, quat)
    q_error(quatd, quat, eo)
    for k in range(3):
        r[k] = vd[k] + c.gain * (pd[k] - p[k])
        r[3 + k] = vd[3 + k] + c.gain * eo[k]
    for j in range(n):
        z[j] = c.ns_gain * (c.qrest[a][j] - c.q[a][j])
    for i in range(6):
        s = 0.0
        for j in range(n):
            s += J[i * n + j] * z[j]
        r[i] -= s
    for i in range(6):
        for k in range(i + 1):
            s = 0.0
            for j in range(n):
                s += J[i * n + j] * J[k * n + j]
            A[6 * i + k] = s
            A[6 * k + i] = s
        A[6 * i + i] += c.damping * c.damping
    cholesky_solve6(A, r)
    det = 1.0
    for i in range(6):
        det *= A[6 * i + i]
    c.manip[a] = det  # sqrt(det(J J^T + lambda^2 I))
    scale = 1.0
    for j in range(n):
        s = z[j]
        for i in range(6):
            s += J[i * n + j] * r[i]
        qdot[j] = s
        if fabs(s) * scale > c.vmax[a][j]:
            scale = c.vmax[a][j] / fabs(s)
    for j in range(n):
        # acceleration and jerk limits of the reference (per joint, at the physics rate)
        # towards the velocity error e with the largest acceleration from which the jerk
        # limit still brakes to zero acceleration as e reaches zero: sqrt(2 j |e|), at most a
        s = scale * qdot[j] - c.qd[a][j]
        bound = sqrt(2.0 * c.jmax[a][j] * fabs(s))
        if bound > c.amax[a][j]:
            bound = c.amax[a][j]
        acc = s / c.dt
        if acc > bound:
            acc = bound
        elif acc < -bound:
            acc = -bound
        if acc - c.qdd[a][j] > c.jmax[a][j] * c.dt:
            acc = c.qdd[a][j] + c.jmax[a][j] * c.dt
        elif acc - c.qdd[a][j] < -c.jmax[a][j] * c.dt:
            acc = c.qdd[a][j] - c.jmax[a][j] * c.dt
        s = c.qd[a][j] + acc * c.dt
        if s > c.vmax[a][j]:
            s = c.vmax[a][j]
        elif s < -c.vmax[a][j]:
            s = -c.vmax[a][j]
        qn = c.q[a][j] + s * c.dt
        # clamp to the range minus the margin, but never pull a reference that starts
        # outside that band back in one step (no velocity spike in the feed-forward)
        if qn < c.qlo[a][j] and qn < c.q[a][j]:
            qn = c.qlo[a][j] if c.q[a][j] > c.qlo[a][j] else c.q[a][j]
            c.saturated = FLAG_JOINT_LIMIT
        elif qn > c.qhi[a][j] and qn > c.q[a][j]:
            qn = c.qhi[a][j] if c.q[a][j] < c.qhi[a][j] else c.q[a][j]
            c.saturated = FLAG_JOINT_LIMIT
        acc = ((qn - c.q[a][j]) / c.dt - c.qd[a][j]) / c.dt
        if fabs(acc) > c.acc_peak[a][j]:
            c.acc_peak[a][j] = fabs(acc)
        if fabs(acc - c.qdd[a][j]) / c.dt > c.jerk_peak[a][j]:
            c.jerk_peak[a][j] = fabs(acc - c.qdd[a][j]) / c.dt
        # a stop at the range bound is not an acceleration to carry on with (no rebound)
        c.qdd[a][j] = c.amax[a][j] if acc > c.amax[a][j] else (
            -c.amax[a][j] if acc < -c.amax[a][j] else acc)
        c.qd[a][j] = (qn - c.q[a][j]) / c.dt
        c.q[a][j] = qn
        if c.act_id[a][j] >= 0:
            c.d.ctrl[c.act_id[a][j]] = qn + c.kvkp[a][j] * c.qd[a][j]


cdef inline void chain_residual(const Chain* c, int a, const double* pd, const double* quatd,
                                double* out) noexcept nogil:
    """IK residual of arm a's reference: position error (m) and angle (rad) to (pd, quatd)."""
    cdef double p[3]
    cdef double R[9]
    cdef double quat[4]
    cdef double eo[3]
    chain_fk(c, a, &c.q[a][0], p, R, NULL, NULL)
    mat2quat(R, quat)
    q_error(quatd, quat, eo)
    out[0] = sqrt((pd[0] - p[0]) ** 2 + (pd[1] - p[1]) ** 2 + (pd[2] - p[2]) ** 2)
    out[1] = sqrt(eo[0] * eo[0] + eo[1] * eo[1] + eo[2] * eo[2])


cdef inline int chain_warn_total(const Chain* c) noexcept nogil:
    return (c.d.warning[mjWARN_BADQPOS].number + c.d.warning[mjWARN_BADQVEL].number
            + c.d.warning[mjWARN_BADQACC].number)


cdef inline int chain_physics_step(Chain* c, double* peaks) noexcept nogil:
    """mj_step; FLAG_DIVERGED on a MuJoCo reset warning or non-finite qpos. ``peaks``
    (nsensordata,) or NULL: elementwise maximum of |sensordata| is accumulated into it."""
    cdef int i, a, j, total
    cdef double v
    cdef double v0[MAXARM][MAXJ]
    for a in range(c.narm):
        for j in range(c.nj[a]):
            v0[a][j] = c.d.qvel[c.dof_adr[a][j]]
    c.step_fn(c.m, c.d)
    total = chain_warn_total(c)
    if total != c.warn_sum:
        c.warn_sum = total
        return FLAG_DIVERGED
    for i in range(c.m.nq):
        if not isfinite(c.d.qpos[i]):
            return FLAG_DIVERGED
    # measured joint acceleration: the velocity change over the step. Not d.qacc: with the
    # implicit(fast) integrator qacc is the explicit acceleration before the implicit damping
    # correction (the servos' kv), up to 7x the acceleration the joints actually have
    for a in range(c.narm):
        for j in range(c.nj[a]):
            v = fabs(c.d.qvel[c.dof_adr[a][j]] - v0[a][j]) / c.dt
            if v > c.meas_peak[a][j]:
                c.meas_peak[a][j] = v
    if peaks != NULL:
        for i in range(c.m.nsensordata):
            v = fabs(c.d.sensordata[i])
            if v > peaks[i]:
                peaks[i] = v
    return 0


cdef inline int chain_step_to(Chain* c, const double* pos, const double* quat, int nsub,
                              double* peaks) noexcept nogil:
    """Interpolate every arm's target to pos (narm x 3) / quat (narm x 4) over nsub physics
    steps (linear, geodesic; constant feed-forward twist); 0 or FLAG_DIVERGED."""
    cdef double p0[MAXARM][3]
    cdef double q0[MAXARM][4]
    cdef double rv[MAXARM][3]
    cdef double vd[MAXARM][6]
    cdef double pd[3]
    cdef double rs[3]
    cdef double dq[4]
    cdef double qd[4]
    cdef double T = nsub * c.dt
    cdef double s
    cdef int a, k, i, status = 0
    for a in range(c.narm):
        for k in range(3):
            p0[a][k] = c.tgt_pos[a][k]
            vd[a][k] = (pos[3 * a + k] - p0[a][k]) / T
        for k in range(4):
            q0[a][k] = c.tgt_quat[a][k]
        q_error(&quat[4 * a], &q0[a][0], &rv[a][0])
        for k in range(3):
            vd[a][3 + k] = rv[a][k] / T
    for i in range(nsub):
        # the error is taken at the desired pose of the substep's start; the update
        # then integrates the reference to the pose at its end
        s = i / <double> nsub
        for a in range(c.narm):
            for k in range(3):
                pd[k] = p0[a][k] + s * (pos[3 * a + k] - p0[a][k])
                rs[k] = s * rv[a][k]
            q_exp(rs, dq)
            q_mul(dq, &q0[a][0], qd)
            chain_update(c, a, pd, qd, &vd[a][0])
        status = chain_physics_step(c, peaks)
        if status:
            break
    for a in range(c.narm):
        for k in range(3):
            c.tgt_pos[a][k] = pos[3 * a + k]
        for k in range(4):
            c.tgt_quat[a][k] = quat[4 * a + k]
    return status


cdef inline void chain_tcp_state(const Chain* c, int a, double* out) noexcept nogil:
    """Measured TCP state of arm a from d.qpos/d.qvel: pos (3), quat wxyz (4), lin, ang vel."""
    cdef double q[MAXJ]
    cdef double R[9]
    cdef double axes[3 * MAXJ]
    cdef double anchors[3 * MAXJ]
    cdef double J[6 * MAXJ]
    cdef int i, j, n = c.nj[a]
    cdef double s
    for j in range(n):
        q[j] = c.d.qpos[c.qpos_adr[a][j]]
    chain_fk(c, a, q, out, R, axes, anchors)
    mat2quat(R, &out[3])
    chain_jac(c, a, out, axes, anchors, J)
    for i in range(6):
        s = 0.0
        for j in range(n):
            s += J[i * n + j] * c.d.qvel[c.dof_adr[a][j]]
        out[7 + i] = s
