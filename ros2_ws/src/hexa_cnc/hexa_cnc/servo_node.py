"""servo: one axis (parameter axis:=1..6) at T_s, the run's controller profile's servo law on the
SDK's axis node.

The contract (lock-step barrier, realtime t0, stamps, QoS, parameters, end of path, a controller's
abort) is hexa_ros.sdk.AxisNode's; this node is the law the profile names
(hexa_cnc.controller.servo_law: the paper's ideal or PID, LinuxCNC's pid, JTC's PID, a plug-in)
on one axis (step_one, the same bits as the in-process runner's)."""

from __future__ import annotations

from hexa_cnc.controller import servo_law
from hexa_common.limits import SIM_LIMITS
from hexa_ros.params import ParamSpec
from hexa_ros.sdk import AxisNode, Setpoint, run

# The launcher's parameters, with the ranges of the core's limit rows (hexa_ros.sdk.AXIS_PARAMS),
# and the profile that names the law.
PARAMS = AxisNode.PARAMS + [
    ParamSpec.of('controller', SIM_LIMITS['controller'], 'paper', 'controller profile (built-in or YAML file)')
]


class Servo(AxisNode):
    PARAMS = PARAMS

    def setup(self) -> None:
        self.core = self.make_law(self.params)
        self._with_accel = self.core.uses_acceleration

    def make_law(self, params: dict):
        """The servo law of the node's parameters, for one axis (the profile's factory)."""
        gains = {k: params[k] for k in ('kp_1_s', 'ki_1_s2', 'kd', 'kff')}
        return servo_law(params['controller'], n_axes=1, T_s_s=params['T_s_s'], servo=params['servo'], gains=gains)

    def command(self, k: int, setpoint: Setpoint, measured: float) -> tuple[float, float]:
        if self._with_accel and setpoint.accel_mm_s2 is not None:
            return self.core.step_one(
                setpoint.position_mm, setpoint.velocity_mm_s, measured, setpoint_accel_mm_s2=setpoint.accel_mm_s2
            )
        return self.core.step_one(setpoint.position_mm, setpoint.velocity_mm_s, measured)

    def finish(self, k: int, measured: float | None) -> None:
        if measured is not None:
            self.core.finish([measured])


def main(argv=None) -> int:
    return run(Servo, argv)


if __name__ == '__main__':
    raise SystemExit(main())
