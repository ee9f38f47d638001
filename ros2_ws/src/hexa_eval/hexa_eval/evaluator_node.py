"""evaluator: the paper's §4 metrics, live and at the end.

Reads every per-tick stream with reliable keep-all QoS (it is not in the lock-step
barrier). Every DIAG_PERIOD_S it evaluates the ticks completed since the last report and
publishes /hexa/diagnostics; when the plant reports 'done' and every tick has arrived it
evaluates the whole run with hexa_eval.runner.evaluate (the function `hexa sim` and
`hexa analyze` use) and publishes /hexa/summary (JSON, transient_local). It also
publishes the run's SimConfig on /hexa/config so a bag alone can be analysed."""
from __future__ import annotations

import json
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RclClock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_eval.bag import task_feed_m_min, ticks_from_messages
from hexa_eval.runner import SimConfig, SimResult, evaluate, prepare
from hexa_ros import conversions, qos, topics
from hexa_ros.lockstep import TickGrid
from hexa_ros.params import ParamSpec, declare_all
from hexa_ros.runtime import node_main

DIAG_PERIOD_S = 0.5
NONE_SENTINEL = -1.0      # ROS parameters cannot be None: negative means "not set"


def config_specs(default: SimConfig | None = None) -> list[ParamSpec]:
    """SimConfig flattened into ROS parameters (nested dataclasses as 'errors.x', 'gains.x', 'axis.x')."""
    flat = flatten_config(default or SimConfig())
    specs = []
    for name, value in flat.items():
        if isinstance(value, str):
            specs.append(ParamSpec(name, value, f'SimConfig {name}'))
        elif isinstance(value, bool):
            specs.append(ParamSpec(name, value, f'SimConfig {name}'))
        elif isinstance(value, int):
            specs.append(ParamSpec(name, value, f'SimConfig {name}', low=0, high=2**31 - 1))
        else:
            specs.append(ParamSpec(name, float(value), f'SimConfig {name} (negative: not set)',
                                   low=-1.0, high=1e12))
    return specs


def flatten_config(config: SimConfig) -> dict:
    """{name: value} with None as NONE_SENTINEL (the launcher writes exactly this)."""
    out = {}
    for key, value in config.to_dict().items():
        if isinstance(value, dict):
            for sub, v in value.items():
                out[f'{key}.{sub}'] = v
        else:
            out[key] = NONE_SENTINEL if value is None else value
    return out


def unflatten_config(values: dict) -> SimConfig:
    doc = {}
    optional = {f for f, v in SimConfig().to_dict().items() if v is None}
    for name, value in values.items():
        if '.' in name:
            key, sub = name.split('.', 1)
            doc.setdefault(key, {})[sub] = value
        elif name in optional and isinstance(value, float) and value < 0:
            doc[name] = None
        else:
            doc[name] = value
    return SimConfig.from_dict(doc)


class Evaluator(Node):
    def __init__(self, **kwargs):
        super().__init__('evaluator', **kwargs)
        values = declare_all(self, config_specs())
        self.config = unflatten_config(values)
        self.prep = prepare(self.config)
        f = self.prep.follower
        self.grid = TickGrid.for_run(self.config.T_p_s, self.config.T_s_s)
        self.n_ticks = self.prep.n_ticks
        self.messages = []           # (topic, msg) in arrival order
        self.counts = {}
        self.status = None
        self.summary = None
        self._live_from = 0
        self._live = {}
        self._pub_config = self.create_publisher(String, topics.CONFIG, qos.TABLE)
        self._pub_summary = self.create_publisher(String, topics.SUMMARY, qos.STATUS)
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
        self._pub_config.publish(String(data=json.dumps(self.config.to_dict())))
        streams = [(JointState, topics.JOINT_STATES), (JointState, topics.TRUE_JOINT_STATES),
                   (PoseStamped, topics.TOOL_POSE)]
        streams += [(JointState, topics.axis_command(i)) for i in topics.AXES]
        streams += [(JointTrajectory, topics.axis_setpoint(i)) for i in topics.AXES]
        for msg_type, name in streams:
            self.create_subscription(msg_type, name, self._collect(name), qos.OBSERVER)
        self.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS)
        # what a complete run delivers on each stream
        self.expected = {topics.JOINT_STATES: self.n_ticks + 1, topics.TRUE_JOINT_STATES: self.n_ticks,
                         topics.TOOL_POSE: self.n_ticks}
        self.expected.update({topics.axis_command(i): self.n_ticks + 1 for i in topics.AXES})
        self.expected.update({topics.axis_setpoint(i): f.n_blocks + 1 for i in topics.AXES})
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(DIAG_PERIOD_S, self._diagnose, clock=steady)

    def _collect(self, name: str):
        def on_message(msg) -> None:
            self.messages.append((name, msg))
            self.counts[name] = self.counts.get(name, 0) + 1
            self._maybe_finish()
        return on_message

    def _on_status(self, msg: String) -> None:
        self.status = json.loads(msg.data)
        self._maybe_finish()

    def _complete(self) -> bool:
        return all(self.counts.get(t, 0) >= n for t, n in self.expected.items())

    def _ticks(self):
        return ticks_from_messages(self.messages, self.grid.T_s_ns, self.grid.t0_ns,
                                   self.prep.follower.n_per_block, self.config.T_p_s, self.config.T_s_s)

    def _maybe_finish(self) -> None:
        if self.summary is not None or self.status is None or self.status.get('state') != 'done':
            return
        if not self._complete():
            return
        ticks = self._ticks()
        errors, summary = evaluate(self.prep, ticks)
        result = SimResult(self.config, ticks, errors, summary, int(self.status.get('fkp_fallbacks', 0)),
                           feed_m_min=task_feed_m_min(self.prep.task))
        self.result = result
        self.summary = summary
        doc = {'summary': summary.to_dict(), 'result': result.to_dict(), 'n_ticks': int(len(ticks.t_s))}
        self._pub_summary.publish(String(data=json.dumps(doc)))
        self._publish_diag(summary.to_dict(), final=True)

    def _diagnose(self) -> None:
        if self.summary is not None:
            return
        n = min(self.counts.get(topics.TOOL_POSE, 0), self.counts.get(topics.TRUE_JOINT_STATES, 0))
        if n <= self._live_from + 1:
            return
        try:
            ticks = self._ticks()
        except Exception:       # a stream is still behind the others: report next time
            return
        part = type(ticks)(*(getattr(ticks, f)[self._live_from:] for f in ticks.__dataclass_fields__))
        _, chunk = evaluate(self.prep, part)
        self._live_from = len(ticks.t_s)
        c = chunk.to_dict()
        for key in ('eps_max_um', 'ez_max_um', 'dev_max_um'):
            if c.get(key) is not None:
                self._live[key] = max(self._live.get(key, -math.inf), c[key])
        for key in ('eps_min_um', 'ez_min_um'):
            if c.get(key) is not None:
                self._live[key] = min(self._live.get(key, math.inf), c[key])
        self._live['ticks'] = self._live_from
        self._publish_diag(self._live, final=False)

    def _publish_diag(self, values: dict, final: bool) -> None:
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name='hexa/evaluator', hardware_id='hexa',
                              message='run summary' if final else f'live, {self._live_from} of {self.n_ticks} ticks')
        st.values = [KeyValue(key=k, value=json.dumps(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = conversions.time_msg(self.get_clock().now().nanoseconds)
        self._pub_diag.publish(arr)


def main(argv=None) -> int:
    return node_main(Evaluator, argv)


if __name__ == '__main__':
    raise SystemExit(main())
