"""A servo law that trips its following error at a fixed tick: the controller abort of the graph
tests (tests/ros/conftest.py's trip_profile loads it by name, in process and in every servo node).

In process it is the six axes' law; in the graph every servo node's, each trips at the same tick and
the first abort is the run's.
"""

from hexa_cnc.exceptions import ControllerAbort
from hexa_cnc.servo import PidServo

TRIP_TICK = 60


class TripAt(PidServo):
    def __init__(self, n_axes, T_s_s, **gains):
        super().__init__(n_axes, T_s_s, **gains)
        self.k = 0

    def _trip(self):
        if self.k == TRIP_TICK:
            raise ControllerAbort('following_error', 'joint 3 following error', axis=3, value_mm=1.5, limit_mm=1.0)
        self.k += 1

    def step(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None):
        self._trip()
        return super().step(setpoint_mm, setpoint_velocity_mm_s, measured_mm)

    def step_one(self, setpoint_mm, setpoint_velocity_mm_s, measured_mm, setpoint_accel_mm_s2=None):
        self._trip()
        return super().step_one(setpoint_mm, setpoint_velocity_mm_s, measured_mm)
