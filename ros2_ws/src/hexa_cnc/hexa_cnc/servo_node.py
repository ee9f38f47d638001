"""servo: one axis (parameter axis:=1..6) at T_s, the run's servo law on the SDK's axis node.

The contract (lock-step barrier, realtime t0, stamps, QoS, parameters, end of path) is
hexa_ros.sdk.AxisNode's; this node is the law: hexa_cnc.servo's IdealServo or PidServo on
one axis (step_one, the same bits as the in-process runner's)."""

from __future__ import annotations

from hexa_cnc.servo import IdealServo, PidServo
from hexa_ros.sdk import AxisNode, Setpoint, run

# The launcher's parameters, with the ranges of the core's limit rows (hexa_ros.sdk.AXIS_PARAMS).
PARAMS = AxisNode.PARAMS


class Servo(AxisNode):
    PARAMS = PARAMS

    def setup(self) -> None:
        self.core = self.make_law(self.params)

    def make_law(self, params: dict):
        """The servo law of the node's parameters, for one axis."""
        if params['servo'] == 'ideal':
            return IdealServo(1)
        return PidServo(1, params['T_s_s'], params['kp_1_s'], params['ki_1_s2'], params['kd'], params['kff'])

    def command(self, k: int, setpoint: Setpoint, measured: float) -> tuple[float, float]:
        return self.core.step_one(setpoint.position_mm, setpoint.velocity_mm_s, measured)


def main(argv=None) -> int:
    return run(Servo, argv)


if __name__ == '__main__':
    raise SystemExit(main())
