"""servo: one axis (parameter axis:=1..6) at T_s. For tick k it needs, stamped for k, the
set-point block covering k (/hexa/axis_<i>/setpoint) and the measurement the plant made
after tick k-1 (/hexa/joint_states stamped k-1); then it publishes its command stamped k
on /hexa/axis_<i>/command (position mm, velocity mm/s). An empty set-point block marks
the end of the path and is answered by an empty command."""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from hexa_cnc.follower import samples_per_interval
from hexa_cnc.servo import IdealServo, PidServo
from hexa_ros import conversions, qos, topics
from hexa_ros.lockstep import TickGrid, TickLoop
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main

END = 'end'

PARAMS = [
    ParamSpec('axis', 1, 'axis (leg) index', low=1, high=6),
    ParamSpec('servo', 'ideal', 'servo law', choices=('ideal', 'pid')),
    ParamSpec('T_p_s', 0.010, 'path-following cycle T_p [s]', low=1e-5, high=1.0),
    ParamSpec('T_s_s', 0.001, 'servo cycle T_s [s]', low=1e-6, high=1.0),
    ParamSpec('kp_1_s', 300.0, 'PID proportional gain [1/s]', low=0.0, high=1e6),
    ParamSpec('ki_1_s2', 0.0, 'PID integral gain [1/s^2]', low=0.0, high=1e9),
    ParamSpec('kd', 0.0, 'PID derivative gain [-]', low=0.0, high=1e3),
    ParamSpec('kff', 1.0, 'velocity feed-forward gain [-]', low=0.0, high=10.0),
    ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep',)),
]


class Servo(Node):
    def __init__(self, **kwargs):
        super().__init__('servo', **kwargs)
        p = declare_all(self, PARAMS)
        self.axis = p['axis']
        self.N = samples_per_interval(p['T_p_s'], p['T_s_s'])
        self.grid = TickGrid.from_periods(p['T_s_s'], self.N)
        self.core = IdealServo(1) if p['servo'] == 'ideal' else \
            PidServo(1, p['T_s_s'], p['kp_1_s'], p['ki_1_s2'], p['kd'], p['kff'])
        self.blocks = {}        # first tick -> (pos (N,), vel (N,)) or END
        self.measured = {}      # tick -> measured length of this axis
        self._pub = self.create_publisher(JointState, topics.axis_command(self.axis), qos.CONTROL)
        self.create_subscription(JointTrajectory, topics.axis_setpoint(self.axis), self._on_block, qos.CONTROL)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_measured, qos.CONTROL)
        self.loop = TickLoop(self.grid, ready=self._ready, act=self._act)
        self._timer = self.create_timer(self.grid.T_s_ns / 1e9, self._on_timer)

    def _on_block(self, msg: JointTrajectory) -> None:
        stamp, _, pos, vel, _ = conversions.trajectory_arrays(msg)
        start = self.grid.tick(stamp)
        self.blocks[start] = END if pos.shape[0] == 0 else (pos[:, 0], vel[:, 0])
        self.loop.pump()

    def _on_measured(self, msg: JointState) -> None:
        stamp, position, _ = conversions.joint_state_arrays(msg)
        self.measured[self.grid.tick(stamp)] = position[self.axis - 1]
        self.loop.pump()

    def _on_timer(self) -> None:
        self.loop.fire(self.get_clock().now().nanoseconds)

    def _ready(self, k: int) -> bool:
        return (k // self.N) * self.N in self.blocks and (k - 1) in self.measured

    def _act(self, k: int) -> None:
        start = (k // self.N) * self.N
        block = self.blocks[start]
        measured = self.measured.pop(k - 1)
        stamp = self.grid.stamp_ns(k)
        name = [conversions.LEG_NAMES[self.axis - 1]]
        if block is END:
            self.loop.last_tick = k
            self._pub.publish(conversions.joint_state(stamp, name, []))
            return
        u = k - start
        cmd = self.core.step(block[0][u:u + 1], block[1][u:u + 1], np.array([measured]))
        self._pub.publish(conversions.joint_state(stamp, name, cmd.position_mm, cmd.velocity_mm_s))
        if u == self.N - 1:
            del self.blocks[start]


def main(argv=None) -> int:
    return node_main(Servo, argv)


if __name__ == '__main__':
    raise SystemExit(main())
