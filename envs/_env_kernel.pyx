# Compiled env-step layout of MPGymEnv (documented in _base.py and _controller.py): action Box
# and clipping, target limits and workspace, gripper commands, observation, safety penalties,
# contact counts and sensor peaks; one control step (``step``) or a whole pose-target episode
# (``run``, no Python between control steps). The controller state is the chain struct of the
# ControllerKernel passed in (_chain.pxd), shared by address.

from libc.math cimport fabs, isfinite, sqrt

from _chain cimport MAXARM, MAXJ, Chain, chain_residual, chain_step_to, chain_tcp_state
cimport _kernel_status as ks
from _quaternion cimport q_error, q_exp, q_log, q_mul

import numpy as np

cdef int CLIPPED_BOTH = ks.FLAG_ACTION_CLIPPED | ks.FLAG_TARGET_CLIPPED


cdef class EnvKernel:
    cdef object owner  # the ControllerKernel whose chain struct this kernel drives
    cdef Chain* c
    cdef double[::1] lo, hi, clipped, prev, obs, safety, peaks
    cdef double[:, ::1] tcp
    cdef unsigned char[::1] arm_geom, allowed
    cdef int pose_off[MAXARM]
    cdef int grip_off[MAXARM]
    cdef double grip_width[MAXARM]
    cdef double[:, ::1] ws_lo  # shared with the env (a test widens the workspace in place)
    cdef double[:, ::1] ws_hi
    cdef double rlo[MAXARM][MAXJ]
    cdef double rhi[MAXARM][MAXJ]
    cdef double obs_ref_quat[MAXARM][4]  # observed quaternions lie in this one's hemisphere
    cdef double max_dp, max_dr, band, vfrac, ik_pos, ik_angle, time_check
    cdef double res[MAXARM][2]
    cdef int nsub, nact
    cdef bint is_pos[64]  # action entry i is a target position (absolute mode)
    cdef bint is_rot[64]  # action entry i is a rotation entry
    cdef double prev_quat[MAXARM][4]  # last commanded quaternion (absolute-mode action rate)
    cdef bint absolute

    def __init__(self, controller_kernel, double[::1] lo, double[::1] hi, list pose_offsets,
                 list grip_offsets, list grip_widths, double[:, ::1] ws_lo,
                 double[:, ::1] ws_hi, list joint_ranges, double max_dp, double max_dr,
                 int nsub, bint absolute, double penalty_band, double vel_fraction,
                 double ik_pos, double ik_angle, double time_check, double[::1] clipped,
                 double[::1] prev, double[::1] obs, double[:, ::1] tcp, double[::1] safety,
                 double[::1] peaks, unsigned char[::1] arm_geom, unsigned char[::1] allowed):
        """Store the layout, the settings and the env's buffers (one call per env)."""
        self.owner = controller_kernel
        self.c = <Chain*> <size_t> controller_kernel.address
        cdef int a, j, k
        self.lo = lo; self.hi = hi; self.nact = lo.shape[0]
        self.ws_lo = ws_lo; self.ws_hi = ws_hi
        if self.nact > 64:
            raise ValueError(f"at most 64 action entries; got {self.nact}")
        for j in range(self.nact):
            self.is_pos[j] = False
            self.is_rot[j] = False
        self.clipped = clipped; self.prev = prev; self.obs = obs; self.tcp = tcp
        self.safety = safety; self.peaks = peaks; self.arm_geom = arm_geom
        self.allowed = allowed
        for a in range(self.c.narm):
            self.pose_off[a] = pose_offsets[a]
            self.grip_off[a] = grip_offsets[a]
            self.grip_width[a] = grip_widths[a]
            for k in range(3):
                self.is_pos[self.pose_off[a] + k] = absolute
                self.is_rot[self.pose_off[a] + 3 + k] = True
            for j in range(self.c.nj[a]):
                self.rlo[a][j] = joint_ranges[a][j][0]
                self.rhi[a][j] = joint_ranges[a][j][1]
            self.obs_ref_quat[a][0] = 1.0
            for k in range(1, 4):
                self.obs_ref_quat[a][k] = 0.0
        self.max_dp = max_dp; self.max_dr = max_dr; self.nsub = nsub; self.absolute = absolute
        self.band = penalty_band; self.vfrac = vel_fraction
        self.ik_pos = ik_pos; self.ik_angle = ik_angle; self.time_check = time_check
        self.reset_rate()

    def reset_rate(self):
        """Forget the previous command: the next action rate is taken against zero actions
        (absolute mode: the identity orientation)."""
        cdef int a, k
        for a in range(MAXARM):
            self.prev_quat[a][0] = 1.0
            for k in range(1, 4):
                self.prev_quat[a][k] = 0.0

    def previous_quaternions(self):
        """The last commanded quaternions (n_arms, 4) (absolute-mode action rate state)."""
        return np.array([[self.prev_quat[a][k] for k in range(4)] for a in range(self.c.narm)])

    def set_previous_quaternions(self, double[:, ::1] quat):
        cdef int a, k
        for a in range(self.c.narm):
            for k in range(4):
                self.prev_quat[a][k] = quat[a, k]

    def set_obs_reference(self, int a, double[::1] quat):
        """Observed TCP quaternions of arm a are signed to lie in quat's hemisphere."""
        cdef int k
        for k in range(4):
            self.obs_ref_quat[a][k] = quat[k]

    # ------------------------------------------------------------------ one control step
    cdef int _targets(self, const double* e, const double* quat_in, bint absolute, double* pos,
                      double* quat) noexcept nogil:
        """Targets of every arm from the effective action e (pose entries at pose_off) and,
        in absolute mode, the commanded quaternions quat_in; returns FLAG_TARGET_CLIPPED."""
        cdef Chain* c = self.c
        cdef int a, k, flags = 0
        cdef double dq[4]
        cdef double r[3]
        cdef double n, f
        cdef const double* act
        for a in range(c.narm):
            act = &e[self.pose_off[a]]
            if absolute:  # move at most max_dp / max_dr towards the commanded pose
                for k in range(3):
                    pos[3 * a + k] = act[k]
                n = sqrt((pos[3 * a] - c.tgt_pos[a][0]) ** 2
                         + (pos[3 * a + 1] - c.tgt_pos[a][1]) ** 2
                         + (pos[3 * a + 2] - c.tgt_pos[a][2]) ** 2)
                if n > self.max_dp:
                    for k in range(3):
                        pos[3 * a + k] = (c.tgt_pos[a][k]
                                          + (pos[3 * a + k] - c.tgt_pos[a][k]) * self.max_dp / n)
                q_error(&quat_in[4 * a], &c.tgt_quat[a][0], r)
                n = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
                f = self.max_dr / n if n > self.max_dr else 1.0
                for k in range(3):
                    r[k] *= f
            else:
                for k in range(3):
                    pos[3 * a + k] = c.tgt_pos[a][k] + act[k]
                    r[k] = act[3 + k]
            q_exp(r, dq)
            q_mul(dq, &c.tgt_quat[a][0], &quat[4 * a])
            n = sqrt(quat[4 * a] ** 2 + quat[4 * a + 1] ** 2 + quat[4 * a + 2] ** 2
                     + quat[4 * a + 3] ** 2)
            for k in range(4):
                quat[4 * a + k] /= n
            for k in range(3):
                if pos[3 * a + k] < self.ws_lo[a, k]:
                    pos[3 * a + k] = self.ws_lo[a, k]; flags = ks.FLAG_TARGET_CLIPPED
                elif pos[3 * a + k] > self.ws_hi[a, k]:
                    pos[3 * a + k] = self.ws_hi[a, k]; flags = ks.FLAG_TARGET_CLIPPED
        return flags

    cdef int _control_step(self, const double* e, const double* quat_in, bint absolute,
                           double* obs, double* tcp, double* safety,
                           double* peaks) noexcept nogil:
        """Apply the effective action e (clipped, n_act), step, observe; returns the flags."""
        cdef Chain* c = self.c
        cdef double pos[3 * MAXARM]
        cdef double quat[4 * MAXARM]
        cdef double t0 = c.d.time, d, rate = 0.0
        cdef double r[3]
        cdef int i, a, k, flags
        for i in range(self.nact):
            if not (absolute and self.is_rot[i]):
                d = e[i] - self.prev[i]
                rate += d * d
            self.prev[i] = e[i]
        if absolute:  # rotation part: squared angle between consecutive commanded orientations
            for a in range(c.narm):
                q_error(&quat_in[4 * a], &self.prev_quat[a][0], r)
                rate += r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
                for k in range(4):
                    self.prev_quat[a][k] = quat_in[4 * a + k]
        for a in range(c.narm):
            if self.grip_off[a] >= 0 and c.grip_act[a] >= 0:
                c.d.ctrl[c.grip_act[a]] = self.grip_width[a] * 0.5 * (e[self.grip_off[a]] + 1.0)
        flags = self._targets(e, quat_in, absolute, pos, quat)
        if peaks != NULL:
            for i in range(c.m.nsensordata):
                peaks[i] = 0.0
        c.saturated = 0
        flags |= chain_step_to(c, pos, quat, self.nsub, peaks if c.m.nsensordata else NULL)
        flags |= c.saturated
        # MuJoCo resets the data itself on a bad acceleration: the clock then jumps back
        if not c.d.time > t0 + self.time_check:
            flags |= ks.FLAG_DIVERGED
        for a in range(c.narm):
            chain_residual(c, a, &c.tgt_pos[a][0], &c.tgt_quat[a][0], &self.res[a][0])
            if self.res[a][0] > self.ik_pos or self.res[a][1] > self.ik_angle:
                flags |= ks.FLAG_IK_RESIDUAL
        self._observe(obs, tcp, safety)
        safety[2] = rate
        return flags

    cdef void _observe(self, double* obs, double* tcp, double* safety) noexcept nogil:
        """Per arm obs (q, qd, tcp pos, tcp quat, [gripper opening]), tcp states (narm x 13),
        safety[0:2] (joint-limit and velocity penalties), safety[3] (arm contacts)."""
        cdef Chain* c = self.c
        cdef int a, j, o = 0, n, g1, g2, bad = 0
        cdef double dlo, dhi, v, jl = 0.0, vl = 0.0
        cdef double* t
        for a in range(c.narm):
            t = &tcp[13 * a]
            chain_tcp_state(c, a, t)
            v = (t[3] * self.obs_ref_quat[a][0] + t[4] * self.obs_ref_quat[a][1]
                 + t[5] * self.obs_ref_quat[a][2] + t[6] * self.obs_ref_quat[a][3])
            if v < 0:
                for j in range(3, 7):
                    t[j] = -t[j]
            n = c.nj[a]
            for j in range(n):
                obs[o + j] = c.d.qpos[c.qpos_adr[a][j]]
                obs[o + n + j] = c.d.qvel[c.dof_adr[a][j]]
                dlo = self.band - (obs[o + j] - self.rlo[a][j])
                dhi = self.band - (self.rhi[a][j] - obs[o + j])
                if dlo > 0:
                    jl += dlo * dlo
                if dhi > 0:
                    jl += dhi * dhi
                v = fabs(obs[o + n + j]) / c.vmax[a][j] - self.vfrac
                if v > 0:
                    vl += v * v
            o += 2 * n
            for j in range(7):
                obs[o + j] = t[j]
            o += 7
            if c.grip_act[a] >= 0:
                obs[o] = c.d.actuator_length[c.grip_act[a]]
                o += 1
        for j in range(c.d.ncon):  # arm contacts with anything but the allowed geoms
            g1 = c.d.contact[j].geom[0]
            g2 = c.d.contact[j].geom[1]
            if g1 < 0 or g2 < 0:
                continue
            if ((self.arm_geom[g1] and not self.allowed[g2])
                    or (self.arm_geom[g2] and not self.allowed[g1])):
                bad += 1
        safety[0] = jl
        safety[1] = vl
        safety[3] = bad

    # ------------------------------------------------------------------ Python API
    def observe(self):
        """Observe into the env's buffers (reset path)."""
        with nogil:
            self._observe(&self.obs[0], &self.tcp[0, 0], &self.safety[0])

    def residual(self):
        """IK residual (narm, 2) of the last control step: position (m), angle (rad)."""
        return np.array([[self.res[a][0], self.res[a][1]]
                         for a in range(self.c.narm)])

    def step(self, double[::1] action):
        """Check, clip and apply an action, step, observe into the env's buffers.

        Returns STATUS_BAD_INPUT (non-finite action, nothing done) or the FLAG_* bits.
        """
        cdef int i, a, flags = 0
        cdef double v
        cdef double quat_in[4 * MAXARM]
        cdef double* e = &self.clipped[0]
        for i in range(self.nact):
            if not isfinite(action[i]):
                return ks.STATUS_BAD_INPUT
        for i in range(self.nact):
            v = action[i]
            if v < self.lo[i]:
                v = self.lo[i]
                flags |= ks.FLAG_ACTION_CLIPPED | (ks.FLAG_TARGET_CLIPPED if self.is_pos[i] else 0)
            elif v > self.hi[i]:
                v = self.hi[i]
                flags |= ks.FLAG_ACTION_CLIPPED | (ks.FLAG_TARGET_CLIPPED if self.is_pos[i] else 0)
            e[i] = v
        with nogil:
            if self.absolute:  # the commanded orientations exp(r)
                for a in range(self.c.narm):
                    q_exp(&e[self.pose_off[a] + 3], &quat_in[4 * a])
            flags |= self._control_step(e, quat_in, self.absolute, &self.obs[0],
                                        &self.tcp[0, 0], &self.safety[0], &self.peaks[0])
        return flags

    def run(self, const double[:, :, ::1] targets, const double[:, ::1] grip, int k0, int k1,
            double[:, ::1] rec_obs, double[:, :, ::1] rec_tcp, double[:, ::1] rec_safety,
            double[:, ::1] rec_peaks, double[:, ::1] rec_qpos, double[:, ::1] rec_qvel,
            double[:, ::1] rec_sensor, double[:, :, ::1] rec_residual, int[::1] rec_flags):
        """Control steps k0..k1-1 to absolute pose targets (n, narm, 7: position, quaternion
        wxyz) with gripper commands grip (n, narm; -1 closed .. +1 open), recording per step.

        Returns the number of steps done (the last one diverged if its flag says so) or
        STATUS_BAD_INPUT if a target is non-finite (nothing done).
        """
        cdef Chain* c = self.c
        cdef int k, a, i, flags, o, done = k1 - k0
        cdef double v
        cdef double* e = &self.clipped[0]
        cdef double quat_in[4 * MAXARM]
        for k in range(k0, k1):
            for a in range(c.narm):
                for i in range(7):
                    if not isfinite(targets[k, a, i]):
                        return ks.STATUS_BAD_INPUT
                if not isfinite(grip[k, a]):
                    return ks.STATUS_BAD_INPUT
        with nogil:
            for k in range(k0, k1):
                flags = 0
                for a in range(c.narm):
                    o = self.pose_off[a]
                    for i in range(3):
                        v = targets[k, a, i]
                        if v < self.ws_lo[a, i]:
                            v = self.ws_lo[a, i]; flags |= CLIPPED_BOTH
                        elif v > self.ws_hi[a, i]:
                            v = self.ws_hi[a, i]; flags |= CLIPPED_BOTH
                        e[o + i] = v
                    for i in range(4):
                        quat_in[4 * a + i] = targets[k, a, 3 + i]
                    q_log(&quat_in[4 * a], &e[o + 3])
                    o = self.grip_off[a]
                    if o >= 0:
                        v = grip[k, a]
                        if v < -1.0:
                            v = -1.0; flags |= ks.FLAG_ACTION_CLIPPED
                        elif v > 1.0:
                            v = 1.0; flags |= ks.FLAG_ACTION_CLIPPED
                        e[o] = v
                flags |= self._control_step(e, quat_in, True, &rec_obs[k, 0],
                                            &rec_tcp[k, 0, 0], &rec_safety[k, 0],
                                            &rec_peaks[k, 0])
                for i in range(c.m.nq):
                    rec_qpos[k, i] = c.d.qpos[i]
                for i in range(c.m.nv):
                    rec_qvel[k, i] = c.d.qvel[i]
                for i in range(c.m.nsensordata):
                    rec_sensor[k, i] = c.d.sensordata[i]
                for a in range(c.narm):
                    rec_residual[k, a, 0] = self.res[a][0]
                    rec_residual[k, a, 1] = self.res[a][1]
                rec_flags[k] = flags
                if flags & ks.FLAG_DIVERGED:
                    done = k + 1 - k0
                    break
        return done


def rotvec_to_quat(const double[:, ::1] r):
    """Target quaternions (n, 4) of rotation vectors (n, 3), exactly as ``step`` forms them
    from absolute actions (so ``run_targets`` with these equals ``step`` bit for bit)."""
    out = np.zeros((r.shape[0], 4))
    cdef double[:, ::1] o = out
    cdef int i
    for i in range(r.shape[0]):
        q_exp(&r[i, 0], &o[i, 0])
    return out
