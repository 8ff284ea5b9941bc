# The few mjData/mjModel fields the compiled env kernels read, declared from MuJoCo's own header
# (mujoco/mjdata.h of the pinned mujoco wheel; setup.py puts its include folder on the path).
# Only declarations: nothing is linked, mj_step is called through its function pointer.

cdef extern from "mujoco/mujoco.h" nogil:
    ctypedef double mjtNum

    ctypedef struct mjWarningStat:
        int number

    ctypedef struct mjContact:
        int geom[2]

    ctypedef struct mjData:
        mjWarningStat warning[8]
        int ncon
        mjtNum time
        mjtNum* qpos
        mjtNum* qvel
        mjtNum* qacc
        mjtNum* ctrl
        mjtNum* actuator_length
        mjtNum* sensordata
        mjContact* contact

    ctypedef struct mjModel:
        int nq
        int nv
        int nu
        int nsensordata

    # mjtWarning: MuJoCo resets the data itself after these (bad qpos, qvel, qacc)
    enum:
        mjWARN_BADQPOS
        mjWARN_BADQVEL
        mjWARN_BADQACC

ctypedef void (*mj_step_fn)(const mjModel* m, mjData* d) noexcept nogil
