"""my_servo: a PID position loop with velocity feed-forward, as a hexa servo node.

The hexa node SDK (hexa_ros.sdk.AxisNode) speaks the graph's contract (docs/topics.md): the
clock, the lock-step barrier, the stamps, the QoS, the parameters the launcher passes (axis,
tp_s, ts_s, mode, the gains kp_1_s, ki_1_s2, kd, kff, ...: ROS names in SI units, which
self.params holds as the core's fields and units, T_p_s, T_s_s, ...; hexa_ros.params). What is
left is the law.

The law is hexa's built-in PidServo (hexa_cnc.servo) written out, so that this servo gives the
same bits as `--servo pid`. Tick k (period T_s), e_k = r_k - y_k (set-point minus measured):

    I_k = I_{k-1} + T_s e_k                       (rectangular, backward)
    D_k = (e_k - e_{k-1}) / T_s,  D_0 = 0         (no derivative kick at the start)
    u_k = kff * rdot_k + kp e_k + ki I_k + kd D_k     [mm/s]

It commands a velocity (what the plant's drive takes with --servo pid) and passes the
set-point position on.

Run it in the graph (after `colcon build` and `source install/setup.bash`):

    hexa run paper-line --servo pid --replace servo=my_servo/my_servo [--composed]
"""

from __future__ import annotations

from hexa_ros.sdk import AxisNode, run


class MyServo(AxisNode):
    # AxisNode.PARAMS declares every parameter the launcher passes a servo; a servo of your own
    # adds its own rows: PARAMS = AxisNode.PARAMS + [ParamSpec('my_gain', 1.0, 'what it does')].
    # `my_servo --help` lists them; the node is named servo_<axis> (AxisNode.NODE_NAME).
    PARAMS = AxisNode.PARAMS

    def setup(self) -> None:
        p = self.params
        self.T_s = p['T_s_s']
        self.kp, self.ki, self.kd, self.kff = p['kp_1_s'], p['ki_1_s2'], p['kd'], p['kff']
        self.integral = 0.0  # I [mm s]
        self.previous_error = None  # e_{k-1} [mm]

    def command(self, k, setpoint, measured):
        r, rdot = setpoint.position_mm, setpoint.velocity_mm_s
        e = r - measured
        derivative = 0.0 if self.previous_error is None else (e - self.previous_error) / self.T_s
        self.integral = self.integral + self.T_s * e
        u = self.kff * rdot + self.kp * e + self.ki * self.integral + self.kd * derivative
        self.previous_error = e
        return r, u


def main(argv=None) -> int:
    return run(MyServo, argv)


if __name__ == '__main__':
    raise SystemExit(main())
