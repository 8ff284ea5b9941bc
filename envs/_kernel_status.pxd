# Status and flag bits shared by the compiled env kernels (_controller_kernels, _env_kernel).
# Python sees them as mp_gym.envs._controller_kernels.STATUS / FLAG_* (re-exported there).

cdef enum:
    STATUS_OK = 0
    STATUS_BAD_INPUT = -1          # non-finite action or target: nothing was done
    FLAG_DIVERGED = 1              # the physics produced a non-finite or reset state
    FLAG_ACTION_CLIPPED = 2        # the action left its Box (clipped)
    FLAG_TARGET_CLIPPED = 4        # a target position left the workspace (clipped)
    FLAG_IK_RESIDUAL = 8           # FK(q_ref) ended farther than the threshold from the target
    FLAG_JOINT_LIMIT = 16          # the reference was held at a joint-range bound
