"""plant: the true machine at T_s, and the owner of /clock in lock-step.

For tick k it waits until its timer has fired for k and all six commands stamped k have
arrived, steps the plant core once (axes, sensors, timing errors, FKP with the true
machine) and publishes, stamped k, /hexa/joint_states (encoder readings, the servos'
feedback), /hexa/true_joint_states (true lengths at the sampling instant) and
/hexa/tool_pose; only then does /clock advance to k+1. Before tick 0 it publishes the
axes' start lengths stamped k = -1. Six empty commands end the run: /hexa/status 'done'.
While waiting it republishes /clock and, after watchdog_s without progress, reports
'stalled' naming the servos whose commands are missing."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_plant.actuator import AxisLimits
from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorModel
from hexa_plant.kinematics import quaternions_from_matrices
from hexa_plant.plant_model import Plant
from hexa_plant.seeds import PathSeeds, seconds_to_ns
from hexa_ros import conversions, qos, topics
from hexa_ros.lockstep import (WATCHDOG_S, ClockOwner, Inbox, Stopwatch, TickGrid, TickLoop, block_ticks,
                               tick_time_s)
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main

STATUS_PERIOD_S = 0.25
END = 'end'


def _field_specs(prefix, instance, what):
    specs = []
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        value = int(value) if isinstance(value, int) else float(value)
        high = 10**9 if isinstance(value, int) else 1e9
        specs.append(ParamSpec(f'{prefix}.{f.name}', value, f'{what}: {f.name}', low=type(value)(0), high=high))
    return specs


PARAMS = [
    ParamSpec('machine', 'paper', 'built-in machine name or machine YAML path'),
    ParamSpec('seed', 0, 'seed of every error draw', low=0, high=2**31 - 1),
    ParamSpec('T_p_s', 0.010, 'path-following cycle T_p [s]', low=1e-5, high=1.0),
    ParamSpec('T_s_s', 0.001, 'servo cycle T_s [s]', low=1e-6, high=1.0),
    ParamSpec('servo', 'ideal', 'servo law the axes answer to', choices=('ideal', 'pid')),
    ParamSpec('expected_readers', 6, 'readers of /hexa/joint_states to wait for before tick 0',
              low=0, high=1000),
    ParamSpec('watchdog_s', WATCHDOG_S, 'wall seconds without progress that count as a stall',
              low=0.1, high=3600.0),
    ParamSpec('mode', 'lockstep', 'timing mode', choices=('lockstep',)),
] + _field_specs('errors', ErrorModel(), 'error model') + _field_specs('axis', AxisLimits(), 'axis model')


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__('plant', **kwargs)
        self.p = p = declare_all(self, PARAMS)
        self.grid = TickGrid.for_run(p['T_p_s'], p['T_s_s'])
        self.machine = load_machine(p['machine'])
        self.errors = ErrorModel(**{k.split('.', 1)[1]: v for k, v in p.items() if k.startswith('errors.')})
        self.axis_limits = AxisLimits(**{k.split('.', 1)[1]: v for k, v in p.items() if k.startswith('axis.')})
        self.core = None
        self._initial_lengths = None
        self.started = False
        self.done = False
        self.inbox = Inbox(list(topics.AXES))
        self._pub_js = self.create_publisher(JointState, topics.JOINT_STATES, qos.CONTROL)
        self._pub_true = self.create_publisher(JointState, topics.TRUE_JOINT_STATES, qos.CONTROL)
        self._pub_pose = self.create_publisher(PoseStamped, topics.TOOL_POSE, qos.CONTROL)
        self._pub_status = self.create_publisher(String, topics.STATUS, qos.STATUS)
        self.clock_owner = ClockOwner(self, self.grid, qos.CLOCK)
        self._cmd_subs = [self.create_subscription(JointState, topics.axis_command(i), self._on_command(i),
                                                   qos.CONTROL) for i in topics.AXES]
        self.create_subscription(JointTrajectory, topics.SETPOINTS, self._on_table, qos.TABLE)
        self.create_subscription(Path, topics.NOMINAL_PATH, self._on_path, qos.TABLE)
        self.N = block_ticks(p['T_p_s'], p['T_s_s'])
        self.path_seeds = None  # hexa_plant.seeds.PathSeeds from /hexa/nominal_path
        self._seeds = {}        # block -> (positions (N,3), R (N,3,3)): the path's pose at each tick
        self.loop = TickLoop(self.grid, ready=self.inbox.has, act=self._step)
        self._timer = self.create_timer(self.grid.T_s_ns / 1e9, self._on_timer)
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._report, clock=steady)
        self.progress = Stopwatch()
        self.stalled = False

    # -- start: the table's first lengths and the start pose, then the reader gate
    def _on_table(self, msg: JointTrajectory) -> None:
        if self._initial_lengths is None:
            self._initial_lengths = conversions.trajectory_arrays(msg)[2][0]
            self._build()

    def _on_path(self, msg: Path) -> None:
        if self.path_seeds is None and msg.poses:
            # Newton seeds: the theoretical path exactly as published (hexa_eval.runner.path_seeds).
            stamps, positions, quaternions = zip(*(conversions.pose_arrays(p) for p in msg.poses))
            self.path_seeds = PathSeeds(np.array(stamps, dtype=np.int64), np.array(positions), np.array(quaternions))
            self._build()

    def _seed(self, k: int):
        j, u = divmod(k, self.N)
        if j not in self._seeds:
            t_s = tick_time_s(j, np.arange(self.N), self.p['T_p_s'], self.p['T_s_s'])
            self._seeds = {j: self.path_seeds.at(seconds_to_ns(t_s))}
        p, R = self._seeds[j]
        return p[u:u + 1], R[u:u + 1]

    def _build(self) -> None:
        if self.core is not None or self._initial_lengths is None or self.path_seeds is None:
            return
        p = self.p
        start_p, start_R = self.path_seeds.start()
        self.core = Plant(self.machine, self.errors, p['seed'], p['T_s_s'], start_position_mm=start_p,
                          start_R=start_R, initial_lengths_mm=self._initial_lengths,
                          servo_mode=p['servo'], axis=self.axis_limits)

    def _gate_open(self) -> bool:
        return (self.core is not None
                and all(s.get_publisher_count() >= 1 for s in self._cmd_subs)
                and self._pub_js.get_subscription_count() >= self.p['expected_readers'])

    def _start(self) -> None:
        self.started = True
        self.progress.touch()
        self._pub_js.publish(conversions.joint_state(self.grid.stamp_ns(-1), conversions.LEG_NAMES,
                                                     self._initial_lengths))
        self.clock_owner.publish(0)

    # -- lock-step
    def _on_command(self, i: int):
        def on_command(msg: JointState) -> None:
            stamp, position, velocity = conversions.joint_state_arrays(msg)
            value = END if position.size == 0 else (position[0], velocity[0] if velocity.size else 0.0)
            self.inbox.put(self.grid.tick(stamp), i, value)
            self.loop.pump()
        return on_command

    def _on_timer(self) -> None:
        if self.started:
            self.loop.fire(self.get_clock().now().nanoseconds)

    def _step(self, k: int) -> None:
        cmds = self.inbox.pop(k)
        if any(v is END for v in cmds.values()):
            if not all(v is END for v in cmds.values()):
                early = [f'servo_{i}' for i, v in cmds.items() if v is END]
                raise RuntimeError(f'tick {k}: {", ".join(early)} ended the path before the others')
            self.done = True
            self.clock_owner.finish()
            self.loop.last_tick = k - 1
            self._report(final_ticks=k)
            return
        pos = np.array([cmds[i][0] for i in topics.AXES])
        vel = np.array([cmds[i][1] for i in topics.AXES])
        seed_p, seed_R = self._seed(k)
        motion, located = self.core.step(pos, vel, seed_p, seed_R)
        q = quaternions_from_matrices(located.R)[0]
        stamp = self.grid.stamp_ns(k)
        self._pub_js.publish(conversions.joint_state(stamp, conversions.LEG_NAMES, motion.measured_mm[0]))
        self._pub_true.publish(conversions.joint_state(stamp, conversions.LEG_NAMES, motion.sampled_mm[0],
                                                       motion.actual_mm[0]))
        self._pub_pose.publish(conversions.pose_stamped(stamp, located.position_mm[0], q))
        self.progress.touch()
        self.clock_owner.publish(k + 1)

    # -- status and watchdog
    def _waiting_for(self) -> list[str]:
        if self.core is None:
            return ['cam (/hexa/setpoints, /hexa/nominal_path)']
        if not self.started:
            out = [f'servo_{i}' for i, s in zip(topics.AXES, self._cmd_subs) if s.get_publisher_count() < 1]
            n = self._pub_js.get_subscription_count()
            if n < self.p['expected_readers']:
                out.append(f'{self.p["expected_readers"] - n} reader(s) of {topics.JOINT_STATES}')
            return out
        return [f'servo_{i}' for i in self.inbox.missing(self.loop.next_tick)]

    def _report(self, final_ticks: int | None = None) -> None:
        if not self.started and not self.done and self._gate_open():
            self._start()
        if self.done and final_ticks is None:
            return
        doc = {'node': self.get_name(), 't0_ns': self.grid.t0_ns, 'T_s_ns': self.grid.T_s_ns,
               'fkp_fallbacks': 0 if self.core is None else int(self.core.fallbacks)}
        if final_ticks is not None:
            doc.update(state='done', n_ticks=final_ticks)
        else:
            idle = self.progress.idle_s()
            state = 'stalled' if idle > self.p['watchdog_s'] else ('running' if self.started else 'waiting')
            doc.update(state=state, tick=self.loop.next_tick, idle_s=round(idle, 3),
                       waiting_for=self._waiting_for())
        self._pub_status.publish(String(data=json.dumps(doc)))


def main(argv=None) -> int:
    return node_main(PlantNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
