# Compiled inner loop of the Cartesian controller (see _controller.py for the documentation).
# Serial-chain forward kinematics and Jacobian, damped least squares with nullspace posture,
# and MuJoCo physics steps called through the C function pointer of mj_step, so one env step
# (frame_skip physics steps) runs without Python in between.

from libc.math cimport cos, fabs, isfinite, sin, sqrt

from _pose_math cimport (
    axis_rot,
    cholesky_solve6,
    mat2quat,
    mat_mul3,
    mat_vec3,
    quat_exp,
    quat_log,
    quat_mul,
)

import numpy as np

cdef enum:
    MAXARM = 2
    MAXJ = 8
    MAXL = 24

ctypedef void (*mj_step_fn)(const void* m, void* d) noexcept nogil


cdef class ControllerKernel:
    cdef public int narm
    cdef int nlink[MAXARM]
    cdef int nj[MAXARM]
    cdef double link_pos[MAXARM][MAXL][3]
    cdef double link_rot[MAXARM][MAXL][9]
    cdef int link_jnt[MAXARM][MAXL]
    cdef int link_perm[MAXARM][MAXL][3]  # signed permutation: column j = sign * column perm
    cdef double link_sign[MAXARM][MAXL][3]
    cdef bint link_is_perm[MAXARM][MAXL]
    cdef double jnt_anchor[MAXARM][MAXJ][3]
    cdef double jnt_axis[MAXARM][MAXJ][3]
    cdef double jnt_ref[MAXARM][MAXJ]
    cdef bint jnt_zaxis[MAXARM][MAXJ]
    cdef bint jnt_anchored[MAXARM][MAXJ]
    cdef double base_pos[MAXARM][3]
    cdef double base_rot[MAXARM][9]
    cdef double site_pos[MAXARM][3]
    cdef double site_rot[MAXARM][9]
    cdef double q[MAXARM][MAXJ]
    cdef double qd[MAXARM][MAXJ]
    cdef double qrest[MAXARM][MAXJ]
    cdef double qlo[MAXARM][MAXJ]
    cdef double qhi[MAXARM][MAXJ]
    cdef double vmax[MAXARM][MAXJ]
    cdef double kvkp[MAXARM][MAXJ]
    cdef int qpos_adr[MAXARM][MAXJ]
    cdef int dof_adr[MAXARM][MAXJ]
    cdef int act_id[MAXARM][MAXJ]
    cdef double tgt_pos[MAXARM][3]
    cdef double tgt_quat[MAXARM][4]
    cdef double residual[MAXARM][2]
    cdef double manip[MAXARM]
    cdef public double gain, damping, ns_gain, dt
    cdef double[::1] qpos
    cdef double[::1] qvel
    cdef double[::1] ctrl
    cdef double[::1] act_length
    cdef int[:] warn  # data.warning.number (strided view): bad qpos/qvel/qacc counters
    cdef int warn_sum
    cdef int grip_act[MAXARM]
    cdef double rlo[MAXARM][MAXJ]
    cdef double rhi[MAXARM][MAXJ]
    cdef int nq
    cdef int nu
    # env step configuration (env_configure)
    cdef double[::1] e_lo
    cdef double[::1] e_hi
    cdef double[::1] e_clipped
    cdef double[::1] e_prev
    cdef double[::1] e_obs
    cdef double[:, ::1] e_tcp
    cdef double[::1] e_safety
    cdef double[:, ::1] e_ws_lo
    cdef double[:, ::1] e_ws_hi
    cdef double[:, ::1] e_act6
    cdef double[:, ::1] e_pos
    cdef double[:, ::1] e_quat
    cdef int e_pose_off[MAXARM]
    cdef int e_grip_off[MAXARM]
    cdef double e_grip_width[MAXARM]
    cdef double e_max_dp, e_max_dr, e_margin, e_vfrac
    cdef double obs_ref_quat[MAXARM][4]  # observed quaternions lie in this one's hemisphere
    cdef int e_nsub
    cdef bint e_absolute
    cdef void* m_ptr
    cdef void* d_ptr
    cdef mj_step_fn step_fn

    def __init__(self, size_t step_address, size_t model_address, size_t data_address,
                 double[::1] qpos, double[::1] qvel, double[::1] ctrl,
                 double[::1] act_length, int[:] warnings, list arms,
                 double gain, double damping, double ns_gain, double dt):
        self.step_fn = <mj_step_fn> step_address
        self.m_ptr = <void*> model_address
        self.d_ptr = <void*> data_address
        self.qpos = qpos
        self.qvel = qvel
        self.ctrl = ctrl
        self.act_length = act_length
        self.warn = warnings
        self.warn_sum = self._warn_total()
        self.nq = qpos.shape[0]
        self.nu = ctrl.shape[0]
        self.gain = gain
        self.damping = damping
        self.ns_gain = ns_gain
        self.dt = dt
        if not 1 <= len(arms) <= MAXARM:
            raise ValueError(f"the controller supports 1 or {MAXARM} arms; got {len(arms)}")
        self.narm = len(arms)
        cdef int a, i, k
        for a in range(MAXARM):
            self.obs_ref_quat[a][0] = 1.0
            for k in range(1, 4):
                self.obs_ref_quat[a][k] = 0.0
        for a in range(self.narm):
            arm = arms[a]
            nl = len(arm["link_pos"])
            nj = len(arm["qpos_adr"])
            if nl > MAXL or nj > MAXJ:
                raise ValueError(f"at most {MAXL} chain bodies and {MAXJ} joints per arm")
            self.nlink[a] = nl
            self.nj[a] = nj
            self.grip_act[a] = arm["gripper_act"]
            for i in range(nl):
                self.link_jnt[a][i] = arm["link_jnt"][i]
                for k in range(3):
                    self.link_pos[a][i][k] = arm["link_pos"][i][k]
                for k in range(9):
                    self.link_rot[a][i][k] = arm["link_rot"][i][k]
                self._classify_rotation(a, i)
            for i in range(nj):
                self.jnt_ref[a][i] = arm["jnt_ref"][i]
                self.qrest[a][i] = arm["rest"][i]
                self.qlo[a][i] = arm["lo"][i]
                self.qhi[a][i] = arm["hi"][i]
                self.rlo[a][i] = arm["range_lo"][i]
                self.rhi[a][i] = arm["range_hi"][i]
                self.vmax[a][i] = arm["vmax"][i]
                self.kvkp[a][i] = arm["kvkp"][i]
                self.qpos_adr[a][i] = arm["qpos_adr"][i]
                self.dof_adr[a][i] = arm["dof_adr"][i]
                self.act_id[a][i] = arm["act_id"][i]
                for k in range(3):
                    self.jnt_anchor[a][i][k] = arm["jnt_anchor"][i][k]
                    self.jnt_axis[a][i][k] = arm["jnt_axis"][i][k]
                self.jnt_zaxis[a][i] = (self.jnt_axis[a][i][0] == 0.0 and
                                        self.jnt_axis[a][i][1] == 0.0 and
                                        self.jnt_axis[a][i][2] == 1.0)
                self.jnt_anchored[a][i] = (self.jnt_anchor[a][i][0] != 0.0 or
                                           self.jnt_anchor[a][i][1] != 0.0 or
                                           self.jnt_anchor[a][i][2] != 0.0)
            for k in range(3):
                self.base_pos[a][k] = arm["base_pos"][k]
                self.site_pos[a][k] = arm["site_pos"][k]
            for k in range(9):
                self.base_rot[a][k] = arm["base_rot"][k]
                self.site_rot[a][k] = arm["site_rot"][k]

    cdef void _classify_rotation(self, int a, int i):
        """Detect fixed link rotations that are signed permutations (e.g. RotX(±π/2), I)."""
        cdef int row, col, hits
        cdef double v
        self.link_is_perm[a][i] = True
        for col in range(3):
            hits = 0
            for row in range(3):
                v = self.link_rot[a][i][3 * row + col]
                if fabs(fabs(v) - 1.0) < 1e-15:
                    hits += 1
                    self.link_perm[a][i][col] = row
                    self.link_sign[a][i][col] = 1.0 if v > 0 else -1.0
                elif fabs(v) > 1e-15:
                    hits = 99
            if hits != 1:
                self.link_is_perm[a][i] = False
        if self.link_is_perm[a][i]:  # snap to the exact permutation
            for col in range(3):
                for row in range(3):
                    self.link_rot[a][i][3 * row + col] = (
                        self.link_sign[a][i][col] if self.link_perm[a][i][col] == row else 0.0)

    # ----------------------------------------------------------------- kinematics
    cdef void _fk(self, int a, const double* qv, double* p, double* R,
                  double* axes, double* anchors) noexcept nogil:
        cdef double Rtmp[9]
        cdef double Rj[9]
        cdef double v[3]
        cdef double c, sn, x0, x1
        cdef int i, j, k
        for k in range(3):
            p[k] = self.base_pos[a][k]
        for k in range(9):
            R[k] = self.base_rot[a][k]
        for i in range(self.nlink[a]):
            mat_vec3(R, &self.link_pos[a][i][0], v)
            p[0] += v[0]; p[1] += v[1]; p[2] += v[2]
            if self.link_is_perm[a][i]:
                for k in range(3):
                    Rtmp[3 * k] = self.link_sign[a][i][0] * R[3 * k + self.link_perm[a][i][0]]
                    Rtmp[3 * k + 1] = self.link_sign[a][i][1] * R[3 * k + self.link_perm[a][i][1]]
                    Rtmp[3 * k + 2] = self.link_sign[a][i][2] * R[3 * k + self.link_perm[a][i][2]]
            else:
                mat_mul3(R, &self.link_rot[a][i][0], Rtmp)
            for k in range(9):
                R[k] = Rtmp[k]
            j = self.link_jnt[a][i]
            if j >= 0:
                mat_vec3(R, &self.jnt_anchor[a][j][0], v)
                v[0] += p[0]; v[1] += p[1]; v[2] += p[2]
                if anchors != NULL:
                    anchors[3 * j] = v[0]; anchors[3 * j + 1] = v[1]; anchors[3 * j + 2] = v[2]
                    mat_vec3(R, &self.jnt_axis[a][j][0], &axes[3 * j])
                if self.jnt_zaxis[a][j]:
                    # R <- R RotZ(t): only the first two columns change
                    c = cos(qv[j] - self.jnt_ref[a][j]); sn = sin(qv[j] - self.jnt_ref[a][j])
                    for k in range(3):
                        x0 = R[3 * k]; x1 = R[3 * k + 1]
                        R[3 * k] = c * x0 + sn * x1
                        R[3 * k + 1] = c * x1 - sn * x0
                else:
                    axis_rot(&self.jnt_axis[a][j][0], qv[j] - self.jnt_ref[a][j], Rj)
                    mat_mul3(R, Rj, Rtmp)
                    for k in range(9):
                        R[k] = Rtmp[k]
                if self.jnt_anchored[a][j]:
                    mat_vec3(R, &self.jnt_anchor[a][j][0], Rj)
                    p[0] = v[0] - Rj[0]; p[1] = v[1] - Rj[1]; p[2] = v[2] - Rj[2]
        mat_vec3(R, &self.site_pos[a][0], v)
        p[0] += v[0]; p[1] += v[1]; p[2] += v[2]
        mat_mul3(R, &self.site_rot[a][0], Rtmp)
        for k in range(9):
            R[k] = Rtmp[k]

    cdef void _jac(self, int a, const double* p, const double* axes, const double* anchors,
                   double* J) noexcept nogil:
        """J is 6 x nj row-major (linear rows 0-2, angular rows 3-5)."""
        cdef int j, n = self.nj[a]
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

    # ------------------------------------------------------------- one DLS update
    cdef void _update(self, int a, const double* pd, const double* quatd,
                      const double* vd) noexcept nogil:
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
        cdef int i, j, k, n = self.nj[a]
        cdef double s, scale, qn, det
        self._fk(a, &self.q[a][0], p, R, axes, anchors)
        self._jac(a, p, axes, anchors, J)
        mat2quat(R, quat)
        quat_log(quatd, quat, eo)
        for k in range(3):
            r[k] = vd[k] + self.gain * (pd[k] - p[k])
            r[3 + k] = vd[3 + k] + self.gain * eo[k]
        for j in range(n):
            z[j] = self.ns_gain * (self.qrest[a][j] - self.q[a][j])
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
            A[6 * i + i] += self.damping * self.damping
        cholesky_solve6(A, r)
        det = 1.0
        for i in range(6):
            det *= A[6 * i + i]
        self.manip[a] = det  # sqrt(det(J J^T + lambda^2 I))
        scale = 1.0
        for j in range(n):
            s = z[j]
            for i in range(6):
                s += J[i * n + j] * r[i]
            qdot[j] = s
            if fabs(s) * scale > self.vmax[a][j]:
                scale = self.vmax[a][j] / fabs(s)
        for j in range(n):
            qn = self.q[a][j] + scale * qdot[j] * self.dt
            # clamp to the range minus the margin, but never pull a reference that starts
            # outside that band back in one step (no velocity spike in the feed-forward)
            if qn < self.qlo[a][j] and qn < self.q[a][j]:
                qn = self.qlo[a][j] if self.q[a][j] > self.qlo[a][j] else self.q[a][j]
            elif qn > self.qhi[a][j] and qn > self.q[a][j]:
                qn = self.qhi[a][j] if self.q[a][j] < self.qhi[a][j] else self.q[a][j]
            self.qd[a][j] = (qn - self.q[a][j]) / self.dt
            self.q[a][j] = qn
            if self.act_id[a][j] >= 0:
                self.ctrl[self.act_id[a][j]] = qn + self.kvkp[a][j] * self.qd[a][j]

    cdef void _residual(self, int a, const double* pd, const double* quatd) noexcept nogil:
        cdef double p[3]
        cdef double R[9]
        cdef double quat[4]
        cdef double eo[3]
        self._fk(a, &self.q[a][0], p, R, NULL, NULL)
        mat2quat(R, quat)
        quat_log(quatd, quat, eo)
        self.residual[a][0] = sqrt((pd[0] - p[0]) ** 2 + (pd[1] - p[1]) ** 2 + (pd[2] - p[2]) ** 2)
        self.residual[a][1] = sqrt(eo[0] * eo[0] + eo[1] * eo[1] + eo[2] * eo[2])

    cdef inline int _warn_total(self) noexcept nogil:
        # mjWARN_BADQPOS = 3, mjWARN_BADQVEL = 4, mjWARN_BADQACC = 5: MuJoCo resets the data
        return self.warn[3] + self.warn[4] + self.warn[5]

    cdef int _physics_step(self) noexcept nogil:
        cdef int i, total
        self.step_fn(self.m_ptr, self.d_ptr)
        total = self._warn_total()
        if total != self.warn_sum:
            self.warn_sum = total
            return 1
        for i in range(self.nq):
            if not isfinite(self.qpos[i]):
                return 1
        return 0

    # --------------------------------------------------------------- Python API
    def set_reference(self, int a, double[::1] q):
        cdef int j
        for j in range(self.nj[a]):
            self.q[a][j] = q[j]
            self.qd[a][j] = 0.0

    def set_reference_from_data(self):
        """q_ref <- measured q for every arm, targets <- FK(q_ref)."""
        cdef int a, j
        cdef double R[9]
        for a in range(self.narm):
            for j in range(self.nj[a]):
                self.q[a][j] = self.qpos[self.qpos_adr[a][j]]
                self.qd[a][j] = 0.0
            self._fk(a, &self.q[a][0], &self.tgt_pos[a][0], R, NULL, NULL)
            mat2quat(R, &self.tgt_quat[a][0])

    def reference(self, int a):
        return np.array([self.q[a][j] for j in range(self.nj[a])]), np.array(
            [self.qd[a][j] for j in range(self.nj[a])])

    def target(self, int a):
        return (np.array([self.tgt_pos[a][k] for k in range(3)]),
                np.array([self.tgt_quat[a][k] for k in range(4)]))

    def set_target(self, int a, double[::1] pos, double[::1] quat):
        cdef int k
        for k in range(3):
            self.tgt_pos[a][k] = pos[k]
        for k in range(4):
            self.tgt_quat[a][k] = quat[k]

    def fk(self, int a, double[::1] q, double[::1] pos_out, double[::1] quat_out,
           double[:, ::1] jac_out=None):
        cdef double R[9]
        cdef double axes[3 * MAXJ]
        cdef double anchors[3 * MAXJ]
        cdef double J[6 * MAXJ]
        cdef int i, j
        self._fk(a, &q[0], &pos_out[0], R, axes, anchors)
        mat2quat(R, &quat_out[0])
        if jac_out is not None:
            self._jac(a, &pos_out[0], axes, anchors, J)
            for i in range(6):
                for j in range(self.nj[a]):
                    jac_out[i, j] = J[i * self.nj[a] + j]

    def tcp_state(self, double[:, ::1] out):
        """Measured TCP state per arm: out[a] = (pos 3, quat wxyz 4, lin vel 3, ang vel 3)."""
        cdef double q[MAXJ]
        cdef double R[9]
        cdef double axes[3 * MAXJ]
        cdef double anchors[3 * MAXJ]
        cdef double J[6 * MAXJ]
        cdef int a, i, j, n
        cdef double s
        with nogil:
            for a in range(self.narm):
                n = self.nj[a]
                for j in range(n):
                    q[j] = self.qpos[self.qpos_adr[a][j]]
                self._fk(a, q, &out[a, 0], R, axes, anchors)
                mat2quat(R, &out[a, 3])
                self._jac(a, &out[a, 0], axes, anchors, J)
                for i in range(6):
                    s = 0.0
                    for j in range(n):
                        s += J[i * n + j] * self.qvel[self.dof_adr[a][j]]
                    out[a, 7 + i] = s

    def step_action(self, double[:, ::1] act, bint absolute, double[:, ::1] ws_lo,
                    double[:, ::1] ws_hi, double max_dp, double max_dr, int nsub,
                    double[:, ::1] pos_buf, double[:, ::1] quat_buf):
        """New targets from a per-arm (dpos, drotvec) or (pos, rotvec) action, then step_to."""
        cdef int a, k
        cdef double dq[4]
        cdef double r[3]
        cdef double n, f
        for a in range(self.narm):
            if absolute:
                for k in range(3):
                    pos_buf[a, k] = act[a, k]
                quat_exp(&act[a, 3], 1.0, &quat_buf[a, 0])
                # limit the per-step change of the target
                n = 0.0
                for k in range(3):
                    n += (pos_buf[a, k] - self.tgt_pos[a][k]) ** 2
                n = sqrt(n)
                if n > max_dp:
                    for k in range(3):
                        pos_buf[a, k] = self.tgt_pos[a][k] + (pos_buf[a, k] - self.tgt_pos[a][k]) * max_dp / n
                quat_log(&quat_buf[a, 0], &self.tgt_quat[a][0], r)
                n = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
                f = max_dr / n if n > max_dr else 1.0
                quat_exp(r, f, dq)
                quat_mul(dq, &self.tgt_quat[a][0], &quat_buf[a, 0])
            else:
                for k in range(3):
                    pos_buf[a, k] = self.tgt_pos[a][k] + act[a, k]
                quat_exp(&act[a, 3], 1.0, dq)
                quat_mul(dq, &self.tgt_quat[a][0], &quat_buf[a, 0])
            n = sqrt(quat_buf[a, 0] ** 2 + quat_buf[a, 1] ** 2 + quat_buf[a, 2] ** 2
                     + quat_buf[a, 3] ** 2)
            for k in range(4):
                quat_buf[a, k] /= n
            for k in range(3):
                if pos_buf[a, k] < ws_lo[a, k]:
                    pos_buf[a, k] = ws_lo[a, k]
                elif pos_buf[a, k] > ws_hi[a, k]:
                    pos_buf[a, k] = ws_hi[a, k]
        return self.step_to(pos_buf, quat_buf, nsub)

    def set_obs_reference(self, int a, double[::1] quat):
        """Observed TCP quaternions of arm a are signed to lie in quat's hemisphere."""
        cdef int k
        for k in range(4):
            self.obs_ref_quat[a][k] = quat[k]

    def env_configure(self, double[::1] lo, double[::1] hi, list pose_offsets, list grip_offsets,
                      list grip_widths, double[:, ::1] ws_lo, double[:, ::1] ws_hi,
                      double max_dp, double max_dr, int nsub, bint absolute,
                      double[::1] clipped, double[::1] prev, double[::1] obs,
                      double[:, ::1] tcp, double[::1] safety, double limit_margin,
                      double vel_fraction):
        """Store the buffers and settings of MPGymEnv.step (one kernel call per env step)."""
        cdef int a
        self.e_lo = lo; self.e_hi = hi; self.e_clipped = clipped; self.e_prev = prev
        self.e_obs = obs; self.e_tcp = tcp; self.e_safety = safety
        self.e_ws_lo = ws_lo; self.e_ws_hi = ws_hi
        self.e_act6 = np.zeros((self.narm, 6)); self.e_pos = np.zeros((self.narm, 3))
        self.e_quat = np.zeros((self.narm, 4))
        for a in range(self.narm):
            self.e_pose_off[a] = pose_offsets[a]
            self.e_grip_off[a] = grip_offsets[a]
            self.e_grip_width[a] = grip_widths[a]
        self.e_max_dp = max_dp; self.e_max_dr = max_dr; self.e_nsub = nsub
        self.e_absolute = absolute; self.e_margin = limit_margin; self.e_vfrac = vel_fraction

    def env_step(self, double[::1] action):
        """Check, clip and apply an action, step, observe the robots.

        Returns -1 (non-finite action, nothing done), else bit 1 = diverged, bit 2 = clipped.
        safety[2] receives the squared action change against the previous clipped action.
        """
        cdef int n = action.shape[0], i, a, k, flags = 0
        cdef double v, d, rate = 0.0
        for i in range(n):
            if not isfinite(action[i]):
                return -1
        for i in range(n):
            v = action[i]
            if v < self.e_lo[i]:
                v = self.e_lo[i]; flags |= 2
            elif v > self.e_hi[i]:
                v = self.e_hi[i]; flags |= 2
            self.e_clipped[i] = v
            d = v - self.e_prev[i]
            rate += d * d
            self.e_prev[i] = v
        for a in range(self.narm):
            for k in range(6):
                self.e_act6[a, k] = self.e_clipped[self.e_pose_off[a] + k]
            if self.e_grip_off[a] >= 0 and self.grip_act[a] >= 0:
                self.ctrl[self.grip_act[a]] = (
                    self.e_grip_width[a] * 0.5 * (self.e_clipped[self.e_grip_off[a]] + 1.0))
        if self.step_action(self.e_act6, self.e_absolute, self.e_ws_lo, self.e_ws_hi,
                            self.e_max_dp, self.e_max_dr, self.e_nsub, self.e_pos, self.e_quat):
            flags |= 1
        self.observe(self.e_obs, self.e_tcp, self.e_safety, self.e_margin, self.e_vfrac)
        self.e_safety[2] = rate
        return flags

    def observe(self, double[::1] obs, double[:, ::1] tcp, double[::1] safety,
                double limit_margin, double vel_fraction):
        """Per arm obs (q, qd, tcp pos, tcp quat, [gripper opening]), tcp states, penalties."""
        cdef int a, j, o = 0, n
        cdef double dlo, dhi, v, jl = 0.0, vl = 0.0
        self.tcp_state(tcp)
        with nogil:
            for a in range(self.narm):
                v = (tcp[a, 3] * self.obs_ref_quat[a][0] + tcp[a, 4] * self.obs_ref_quat[a][1]
                     + tcp[a, 5] * self.obs_ref_quat[a][2] + tcp[a, 6] * self.obs_ref_quat[a][3])
                if v < 0:
                    for j in range(3, 7):
                        tcp[a, j] = -tcp[a, j]
                n = self.nj[a]
                for j in range(n):
                    obs[o + j] = self.qpos[self.qpos_adr[a][j]]
                    obs[o + n + j] = self.qvel[self.dof_adr[a][j]]
                    dlo = limit_margin - (obs[o + j] - self.rlo[a][j])
                    dhi = limit_margin - (self.rhi[a][j] - obs[o + j])
                    if dlo > 0:
                        jl += dlo * dlo
                    if dhi > 0:
                        jl += dhi * dhi
                    v = fabs(obs[o + n + j]) / self.vmax[a][j] - vel_fraction
                    if v > 0:
                        vl += v * v
                o += 2 * n
                for j in range(7):
                    obs[o + j] = tcp[a, j]
                o += 7
                if self.grip_act[a] >= 0:
                    obs[o] = self.act_length[self.grip_act[a]]
                    o += 1
            safety[0] = jl
            safety[1] = vl
        return o

    def step_to(self, double[:, ::1] pos, double[:, ::1] quat, int nsub):
        """Interpolate every arm's target to (pos, quat) over nsub physics steps; 0 if ok."""
        cdef double p0[MAXARM][3]
        cdef double q0[MAXARM][4]
        cdef double rv[MAXARM][3]
        cdef double vd[MAXARM][6]
        cdef double pd[3]
        cdef double dq[4]
        cdef double qd[4]
        cdef double T = nsub * self.dt
        cdef double s
        cdef int a, k, i, status = 0
        with nogil:
            for a in range(self.narm):
                for k in range(3):
                    p0[a][k] = self.tgt_pos[a][k]
                    vd[a][k] = (pos[a, k] - p0[a][k]) / T
                for k in range(4):
                    q0[a][k] = self.tgt_quat[a][k]
                quat_log(&quat[a, 0], &q0[a][0], &rv[a][0])
                for k in range(3):
                    vd[a][3 + k] = rv[a][k] / T
            for i in range(nsub):
                # the error is taken at the desired pose of the substep's start; the update
                # then integrates the reference to the pose at its end
                s = i / <double> nsub
                for a in range(self.narm):
                    for k in range(3):
                        pd[k] = p0[a][k] + s * (pos[a, k] - p0[a][k])
                    quat_exp(&rv[a][0], s, dq)
                    quat_mul(dq, &q0[a][0], qd)
                    self._update(a, pd, qd, &vd[a][0])
                if self._physics_step():
                    status = 1
                    break
            for a in range(self.narm):
                for k in range(3):
                    self.tgt_pos[a][k] = pos[a, k]
                for k in range(4):
                    self.tgt_quat[a][k] = quat[a, k]
        return status

    def track(self, double[:, :, ::1] pos, double[:, :, ::1] quat, double[:, :, ::1] vel,
              bint physics, double[:, :, ::1] q_out, double[:, :, ::1] qd_out,
              double[:, :, ::1] res_out, double[:, ::1] manip_out, double[:, ::1] ctrl_out):
        """Follow sampled poses, one sample per physics step (kinematics only if not physics).

        Returns the number of steps done (< n if the physics diverged).
        """
        cdef int n = pos.shape[0], i, a, j, k, done = n
        with nogil:
            for i in range(n):
                for a in range(self.narm):
                    # error at the previous sample (the last target for i = 0), feed-forward
                    # to this one: in steady state FK(q_ref) lands on sample i exactly
                    if i == 0:
                        self._update(a, &self.tgt_pos[a][0], &self.tgt_quat[a][0], &vel[i, a, 0])
                    else:
                        self._update(a, &pos[i - 1, a, 0], &quat[i - 1, a, 0], &vel[i, a, 0])
                    self._residual(a, &pos[i, a, 0], &quat[i, a, 0])
                    for j in range(self.nj[a]):
                        q_out[i, a, j] = self.q[a][j]
                        qd_out[i, a, j] = self.qd[a][j]
                    res_out[i, a, 0] = self.residual[a][0]
                    res_out[i, a, 1] = self.residual[a][1]
                    manip_out[i, a] = self.manip[a]
                for k in range(self.nu):
                    ctrl_out[i, k] = self.ctrl[k]
                if physics and self._physics_step():
                    done = i
                    break
            for a in range(self.narm):
                for k in range(3):
                    self.tgt_pos[a][k] = pos[n - 1, a, k]
                for k in range(4):
                    self.tgt_quat[a][k] = quat[n - 1, a, k]
        return done

    def play(self, double[:, ::1] ctrl_seq, double[:, ::1] qpos_out):
        """Run physics with a precomputed ctrl sequence; records qpos after each step."""
        cdef int n = ctrl_seq.shape[0], i, k, done = n
        with nogil:
            for i in range(n):
                for k in range(self.nu):
                    self.ctrl[k] = ctrl_seq[i, k]
                if self._physics_step():
                    done = i
                    break
                for k in range(self.nq):
                    qpos_out[i, k] = self.qpos[k]
        return done
