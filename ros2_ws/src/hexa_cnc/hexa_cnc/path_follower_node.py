"""path_follower: interpolates the set-point table, one block of N = floor(T_p/T_s)
points per axis every T_p, on /hexa/axis_<i>/setpoint stamped with the block's first tick.

Lock-step: the T_p timer runs on /clock; block j is published when the timer has fired
for tick j*N and the table has arrived. After the last block an empty trajectory stamped
at the next block start marks the end of the path."""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from hexa_cnc.follower import PathFollower
from hexa_ros import conversions, qos, topics
from hexa_ros.lockstep import TickGrid, TickLoop
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main

PARAMS = [
    ParamSpec('order', 3, 'interpolation order', choices=(1, 2, 21, 3, 5)),
    ParamSpec('T_p_s', 0.010, 'path-following cycle T_p [s]', low=1e-5, high=1.0),
    ParamSpec('T_s_s', 0.001, 'servo cycle T_s [s]', low=1e-6, high=1.0),
    ParamSpec('accel_max_mm_s2', 0.0, 'order 21 fixed acceleration [mm/s^2] (0: calculated)',
              low=0.0, high=1e9),
    ParamSpec('setpoint_resolution_mm', 1e-4, 'set-point digitization [mm] (0: off)', low=0.0, high=10.0),
    ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep',)),
]


class Follower(Node):
    def __init__(self, **kwargs):
        super().__init__('path_follower', **kwargs)
        self.p = declare_all(self, PARAMS)
        from hexa_cnc.follower import samples_per_interval
        self.N = samples_per_interval(self.p['T_p_s'], self.p['T_s_s'])
        self.ticks = TickGrid.from_periods(self.p['T_s_s'], self.N)
        block_grid = TickGrid(T_s_ns=self.ticks.block_ns, block_ticks=1, t0_ns=self.ticks.t0_ns)
        self.follower = None
        self._pubs = {i: self.create_publisher(JointTrajectory, topics.axis_setpoint(i), qos.CONTROL)
                      for i in topics.AXES}
        self._sub = self.create_subscription(JointTrajectory, topics.SETPOINTS, self._on_table, qos.TABLE)
        self.loop = TickLoop(block_grid, ready=lambda j: self.follower is not None, act=self._publish_block)
        self._timer = self.create_timer(self.ticks.block_ns / 1e9, self._on_timer)

    def _on_table(self, msg: JointTrajectory) -> None:
        if self.follower is not None:
            return
        _, t_ns, length, vel, acc = conversions.trajectory_arrays(msg)
        p = self.p
        self.follower = PathFollower(conversions.seconds(t_ns), length, vel, acc, p['order'], p['T_p_s'],
                                     p['T_s_s'], accel_max_mm_s2=p['accel_max_mm_s2'] or None,
                                     resolution_mm=p['setpoint_resolution_mm'] or None)
        self.loop.last_tick = self.follower.n_blocks
        self.loop.pump()

    def _on_timer(self) -> None:
        self.loop.fire(self.get_clock().now().nanoseconds)

    def _publish_block(self, j: int) -> None:
        stamp = self.ticks.stamp_ns(j * self.N)
        if j == self.follower.n_blocks:          # end of path marker
            for i, pub in self._pubs.items():
                pub.publish(conversions.trajectory(stamp, [conversions.LEG_NAMES[i - 1]], [], np.empty((0, 1))))
            return
        _, pos, vel = self.follower.block(j)
        times = [u * self.ticks.T_s_ns for u in range(self.N)]
        for i, pub in self._pubs.items():
            pub.publish(conversions.trajectory(stamp, [conversions.LEG_NAMES[i - 1]], times,
                                               pos[:, i - 1:i], vel[:, i - 1:i]))


def main(argv=None) -> int:
    return node_main(Follower, argv)


if __name__ == '__main__':
    raise SystemExit(main())
