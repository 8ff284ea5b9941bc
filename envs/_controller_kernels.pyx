# Compiled Cartesian controller (documented in _controller.py): the Python face of the chain
# struct of _chain.pxd (serial-chain FK and Jacobian, DLS reference, physics steps through the
# C function pointer of mj_step). The env-step layout is the other kernel, _env_kernel.pyx.

from libc.math cimport fabs

from _chain cimport (
    MAXARM,
    MAXJ,
    MAXL,
    Chain,
    chain_fk,
    chain_jac,
    chain_physics_step,
    chain_residual,
    chain_step_to,
    chain_tcp_state,
    chain_update,
    chain_warn_total,
)
cimport _kernel_status as ks
from _mujoco_data cimport mj_step_fn, mjData, mjModel
from _pose_math cimport mat2quat

import numpy as np

# the shared status constants (_kernel_status.pxd), for Python
STATUS_OK = ks.STATUS_OK
STATUS_BAD_INPUT = ks.STATUS_BAD_INPUT
FLAG_DIVERGED = ks.FLAG_DIVERGED
FLAG_ACTION_CLIPPED = ks.FLAG_ACTION_CLIPPED
FLAG_TARGET_CLIPPED = ks.FLAG_TARGET_CLIPPED
FLAG_IK_RESIDUAL = ks.FLAG_IK_RESIDUAL
FLAG_JOINT_LIMIT = ks.FLAG_JOINT_LIMIT


cdef class ControllerKernel:
    cdef Chain c

    def __init__(self, size_t step_address, size_t model_address, size_t data_address,
                 list arms, double gain, double damping, double ns_gain, double dt):
        cdef Chain* c = &self.c
        c.step_fn = <mj_step_fn> step_address
        c.m = <const mjModel*> model_address
        c.d = <mjData*> data_address
        c.warn_sum = chain_warn_total(c)
        c.gain = gain
        c.damping = damping
        c.ns_gain = ns_gain
        c.dt = dt
        c.saturated = 0
        if not 1 <= len(arms) <= MAXARM:
            raise ValueError(f"the controller supports 1 or {MAXARM} arms; got {len(arms)}")
        c.narm = len(arms)
        cdef int a, i, k
        for a in range(c.narm):
            arm = arms[a]
            nl = len(arm["link_pos"])
            nj = len(arm["qpos_adr"])
            if nl > MAXL or nj > MAXJ:
                raise ValueError(f"at most {MAXL} chain bodies and {MAXJ} joints per arm")
            c.nlink[a] = nl
            c.nj[a] = nj
            c.grip_act[a] = arm["gripper_act"]
            for i in range(nl):
                c.link_jnt[a][i] = arm["link_jnt"][i]
                for k in range(3):
                    c.link_pos[a][i][k] = arm["link_pos"][i][k]
                for k in range(9):
                    c.link_rot[a][i][k] = arm["link_rot"][i][k]
                self._classify_rotation(a, i)
            for i in range(nj):
                c.jnt_ref[a][i] = arm["jnt_ref"][i]
                c.qrest[a][i] = arm["rest"][i]
                c.qlo[a][i] = arm["lo"][i]
                c.qhi[a][i] = arm["hi"][i]
                c.vmax[a][i] = arm["vmax"][i]
                c.amax[a][i] = arm["amax"][i]
                c.jmax[a][i] = arm["jmax"][i]
                c.kvkp[a][i] = arm["kvkp"][i]
                c.qpos_adr[a][i] = arm["qpos_adr"][i]
                c.dof_adr[a][i] = arm["dof_adr"][i]
                c.act_id[a][i] = arm["act_id"][i]
                for k in range(3):
                    c.jnt_anchor[a][i][k] = arm["jnt_anchor"][i][k]
                    c.jnt_axis[a][i][k] = arm["jnt_axis"][i][k]
                c.jnt_zaxis[a][i] = (c.jnt_axis[a][i][0] == 0.0 and c.jnt_axis[a][i][1] == 0.0
                                     and c.jnt_axis[a][i][2] == 1.0)
                c.jnt_anchored[a][i] = (c.jnt_anchor[a][i][0] != 0.0 or
                                        c.jnt_anchor[a][i][1] != 0.0 or
                                        c.jnt_anchor[a][i][2] != 0.0)
            for k in range(3):
                c.base_pos[a][k] = arm["base_pos"][k]
                c.site_pos[a][k] = arm["site_pos"][k]
            for k in range(9):
                c.base_rot[a][k] = arm["base_rot"][k]
                c.site_rot[a][k] = arm["site_rot"][k]

    cdef void _classify_rotation(self, int a, int i):
        """Detect fixed link rotations that are signed permutations (e.g. RotX(±π/2), I)."""
        cdef Chain* c = &self.c
        cdef int row, col, hits
        cdef double v
        c.link_is_perm[a][i] = True
        for col in range(3):
            hits = 0
            for row in range(3):
                v = c.link_rot[a][i][3 * row + col]
                if fabs(fabs(v) - 1.0) < 1e-15:
                    hits += 1
                    c.link_perm[a][i][col] = row
                    c.link_sign[a][i][col] = 1.0 if v > 0 else -1.0
                elif fabs(v) > 1e-15:
                    hits = 99
            if hits != 1:
                c.link_is_perm[a][i] = False
        if c.link_is_perm[a][i]:  # snap to the exact permutation
            for col in range(3):
                for row in range(3):
                    c.link_rot[a][i][3 * row + col] = (
                        c.link_sign[a][i][col] if c.link_perm[a][i][col] == row else 0.0)

    @property
    def address(self):
        """Address of the chain struct (for _env_kernel.EnvKernel; valid while self lives)."""
        return <size_t> &self.c

    @property
    def narm(self):
        return self.c.narm

    # --------------------------------------------------------------- Python API
    def set_reference(self, int a, double[::1] q):
        cdef int j
        for j in range(self.c.nj[a]):
            self.c.q[a][j] = q[j]
            self.c.qd[a][j] = 0.0
            self.c.qdd[a][j] = 0.0

    def set_reference_from_data(self):
        """q_ref <- measured q for every arm, targets <- FK(q_ref)."""
        cdef Chain* c = &self.c
        cdef int a, j
        cdef double R[9]
        for a in range(c.narm):
            for j in range(c.nj[a]):
                c.q[a][j] = c.d.qpos[c.qpos_adr[a][j]]
                c.qd[a][j] = 0.0
                c.qdd[a][j] = 0.0
                c.acc_peak[a][j] = 0.0
                c.jerk_peak[a][j] = 0.0
                c.meas_peak[a][j] = 0.0
            chain_fk(c, a, &c.q[a][0], &c.tgt_pos[a][0], R, NULL, NULL)
            mat2quat(R, &c.tgt_quat[a][0])

    def peaks(self, int a):
        """Since the last reset: max |reference acceleration|, |reference jerk| and |measured
        acceleration| per joint of arm a (three arrays (nj,))."""
        n = self.c.nj[a]
        return (np.array([self.c.acc_peak[a][j] for j in range(n)]),
                np.array([self.c.jerk_peak[a][j] for j in range(n)]),
                np.array([self.c.meas_peak[a][j] for j in range(n)]))

    def reference_state(self, int a):
        """(q_ref, its velocity, its acceleration) of arm a: what the limiter carries on."""
        n = self.c.nj[a]
        return (np.array([self.c.q[a][j] for j in range(n)]),
                np.array([self.c.qd[a][j] for j in range(n)]),
                np.array([self.c.qdd[a][j] for j in range(n)]))

    def set_reference_state(self, int a, double[::1] q, double[::1] qd, double[::1] qdd):
        cdef int j
        for j in range(self.c.nj[a]):
            self.c.q[a][j] = q[j]
            self.c.qd[a][j] = qd[j]
            self.c.qdd[a][j] = qdd[j]

    def reference(self, int a):
        return (np.array([self.c.q[a][j] for j in range(self.c.nj[a])]),
                np.array([self.c.qd[a][j] for j in range(self.c.nj[a])]))

    def target(self, int a):
        return (np.array([self.c.tgt_pos[a][k] for k in range(3)]),
                np.array([self.c.tgt_quat[a][k] for k in range(4)]))

    def set_target(self, int a, double[::1] pos, double[::1] quat):
        cdef int k
        for k in range(3):
            self.c.tgt_pos[a][k] = pos[k]
        for k in range(4):
            self.c.tgt_quat[a][k] = quat[k]

    def fk(self, int a, double[::1] q, double[::1] pos_out, double[::1] quat_out,
           double[:, ::1] jac_out=None):
        cdef double R[9]
        cdef double axes[3 * MAXJ]
        cdef double anchors[3 * MAXJ]
        cdef double J[6 * MAXJ]
        cdef int i, j
        chain_fk(&self.c, a, &q[0], &pos_out[0], R, axes, anchors)
        mat2quat(R, &quat_out[0])
        if jac_out is not None:
            chain_jac(&self.c, a, &pos_out[0], axes, anchors, J)
            for i in range(6):
                for j in range(self.c.nj[a]):
                    jac_out[i, j] = J[i * self.c.nj[a] + j]

    def tcp_state(self, double[:, ::1] out):
        """Measured TCP state per arm: out[a] = (pos 3, quat wxyz 4, lin vel 3, ang vel 3)."""
        cdef int a
        with nogil:
            for a in range(self.c.narm):
                chain_tcp_state(&self.c, a, &out[a, 0])

    def step_to(self, double[:, ::1] pos, double[:, ::1] quat, int nsub):
        """Interpolate every arm's target to (pos, quat) over nsub physics steps; 0 if ok."""
        cdef int status
        with nogil:
            status = chain_step_to(&self.c, &pos[0, 0], &quat[0, 0], nsub, NULL)
        return status

    def track(self, double[:, :, ::1] pos, double[:, :, ::1] quat, double[:, :, ::1] vel,
              bint physics, double[:, :, ::1] q_out, double[:, :, ::1] qd_out,
              double[:, :, ::1] res_out, double[:, ::1] manip_out, double[:, ::1] ctrl_out):
        """Follow sampled poses, one sample per physics step (kinematics only if not physics).

        Returns the number of steps done (< n if the physics diverged).
        """
        cdef Chain* c = &self.c
        cdef int n = pos.shape[0], i, a, j, k, done = n
        with nogil:
            for i in range(n):
                for a in range(c.narm):
                    # error at the previous sample (the last target for i = 0), feed-forward
                    # to this one: in steady state FK(q_ref) lands on sample i exactly
                    if i == 0:
                        chain_update(c, a, &c.tgt_pos[a][0], &c.tgt_quat[a][0], &vel[i, a, 0])
                    else:
                        chain_update(c, a, &pos[i - 1, a, 0], &quat[i - 1, a, 0], &vel[i, a, 0])
                    chain_residual(c, a, &pos[i, a, 0], &quat[i, a, 0], &res_out[i, a, 0])
                    for j in range(c.nj[a]):
                        q_out[i, a, j] = c.q[a][j]
                        qd_out[i, a, j] = c.qd[a][j]
                    manip_out[i, a] = c.manip[a]
                for k in range(c.m.nu):
                    ctrl_out[i, k] = c.d.ctrl[k]
                if physics and chain_physics_step(c, NULL):
                    done = i
                    break
            for a in range(c.narm):
                for k in range(3):
                    c.tgt_pos[a][k] = pos[n - 1, a, k]
                for k in range(4):
                    c.tgt_quat[a][k] = quat[n - 1, a, k]
        return done

    def play(self, double[:, ::1] ctrl_seq, double[:, ::1] qpos_out):
        """Run physics with a precomputed ctrl sequence; records qpos after each step."""
        cdef Chain* c = &self.c
        cdef int n = ctrl_seq.shape[0], i, k, done = n
        with nogil:
            for i in range(n):
                for k in range(c.m.nu):
                    c.d.ctrl[k] = ctrl_seq[i, k]
                if chain_physics_step(c, NULL):
                    done = i
                    break
                for k in range(c.m.nq):
                    qpos_out[i, k] = c.d.qpos[k]
        return done
