"""MuJoCo Gymnasium environments of mp_gym: robots, the Cartesian controller and the tasks."""

__all__: list[str] = []
