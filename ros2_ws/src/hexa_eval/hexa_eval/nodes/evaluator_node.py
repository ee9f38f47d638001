"""evaluator: the paper's §4 metrics, live and at the end.

It reads the streams the metrics need, /hexa/tool_pose and /hexa/true_joint_states, and
those of the servos' following error, /hexa/joint_states and the set-point blocks, raw with
reliable keep-all QoS, in batches every TAKE_PERIOD_S (hexa_ros.batch: it is not in the
lock-step barrier), decoded by hexa_ros.wire as `hexa analyze` decodes a bag. Every
EVAL_PERIOD_S it evaluates the ticks completed since (hexa_eval.live: the rows `hexa sim`
computes, chunk by chunk) and publishes their errors on `errors` (sensor_msgs/JointState, one
message per cutting tick stamped with it, positions in metres: |ε|, ε_z, ε_tang, ε_trans, ‖δ‖);
every DIAG_PERIOD_S it publishes the running metrics on /hexa/diagnostics. When the plant
reports 'done' and every tick it stepped has arrived it evaluates the rest, and the summary over
the whole run (hexa_eval.live.LiveEvaluation.finish: runner.evaluate's, bit for bit) goes out on
/hexa/summary (JSON, transient_local) and in the final diagnostics. It also publishes the run's
SimConfig on /hexa/config so a bag alone can be analysed.

The diagnostics' level tells the truth (hexa_eval.live.health): ERROR when the plant reports a
stall or a node of the run (parameter expected_nodes, which the launcher sets) left the graph;
WARN when the deviation left the tolerance tube (so far, or over the run) or the controller
aborted the run; OK otherwise.

A run the controller aborted (the plant's 'done' names the servos that ended it, ended_by)
is evaluated over the ticks before the abort once the abort itself (/hexa/abort) has arrived;
the summary then holds it, and no summary values when no cutting tick ran."""

from __future__ import annotations

import json
import struct

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from hexa_cam.feed_plan import FEED_PLAN_LIMIT
from hexa_common.limits import AXIS_LIMITS, GAIN_LIMITS, SIM_LIMITS
from hexa_common.timegrid import NS_PER_S
from hexa_eval.bag import RunResult, TickStreams, config_document, task_feed_m_min
from hexa_eval.exceptions import BagError, MetricsError
from hexa_eval.live import ERROR_NAMES, LiveEvaluation, NodeWatch, health, ready_stamps, running_metrics
from hexa_eval.runner import SimConfig, _cut_path, _plan_report, prepare
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_ros import conversions, qos, topics
from hexa_ros.batch import TAKE_PERIOD_S, BatchReader
from hexa_ros.params import FRAME_PREFIX, ParamSpec, declare_all, parameter_name, si_limit
from hexa_ros.runtime import node_main
from hexa_ros.sim_time import setup_sim_time
from hexa_ros.timers import create_timer

# The errors topic trails the plant by at most this (and a block's poses). An evaluation costs ~3 ms
# whatever its size (numpy calls per chunk, hexa_cam's task functions): 4 a second keep it near 1 % of
# a core at any tick rate (bench/bench_evaluator.py, paper line: 10 a second cost the evaluator 40 %
# more CPU than main's live-then-whole evaluation; 4 a second, within the noise).
EVAL_PERIOD_S = 0.25
DIAG_PERIOD_S = 0.5
#: How long the final diagnostics may take to be acknowledged before the summary ends the run.
FINAL_DIAGNOSTICS_ACK_S = 1.0
#: Diagnostic levels by hexa_eval.live's (OK, WARN, ERROR).
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
EXPECTED_NODES = ParamSpec(
    'expected_nodes',
    [''],  # a string list ROS can type ([] it cannot); '' names no node
    "the run's nodes (names in this node's namespace; the launcher lists its plan): one that leaves "
    'the graph during the run is an ERROR in the diagnostics',
)
NONE_SENTINEL = -1.0  # ROS parameters cannot be None: -1 means "not set" (no limit row admits it)
NONE_TEXT = ''  # the same for a text field (no text row admits an empty string)
#: The limit rows of SimConfig's fields and of its groups' (hexa_common.limits, hexa_plant.errors).
_GROUP_LIMITS = {'': SIM_LIMITS, 'errors': ERROR_LIMITS, 'gains': GAIN_LIMITS, 'axis': AXIS_LIMITS}


def config_specs(default: SimConfig | None = None) -> list[ParamSpec]:
    """SimConfig flattened into ROS parameters (nested dataclasses as 'errors.x', 'gains.x', 'axis.x'),
    each typed, ranged and checked by its field's limit row (the rows SimConfig itself checks)."""
    config = default or SimConfig()
    specs = []
    for name, value in flatten_config(config).items():
        group, _, field = name.rpartition('.')
        limit = FEED_PLAN_LIMIT if name == 'feed_plan' else _GROUP_LIMITS[group][field]
        unset = _unset(limit)
        if unset is not None and value == unset:
            value = None
        si = si_limit(name, limit)  # the parameter's SI unit (hexa_ros.params.SI_PARAMETERS)
        what = si.help + (f' [{si.unit}]' if si.unit else '')
        specs.append(
            ParamSpec.of(
                name,
                limit,
                value,
                (
                    f'SimConfig feed_m_min auto ({parameter_name("feed_m_min")}: its F): {what}'
                    if name == 'feed_plan'
                    else f'SimConfig {name}: {what}'
                )
                + (f' ({unset!r}: not set)' if unset is not None else ''),
                unset=unset,
            )
        )
    return specs


def node_specs() -> list[ParamSpec]:
    """Every parameter the node declares: SimConfig's and its own (expected_nodes)."""
    return config_specs() + [EXPECTED_NODES, FRAME_PREFIX]


def _unset(limit):
    """The "not set" value of a nullable row's parameter (None for a row that must be set)."""
    if not limit.nullable:
        return None
    return NONE_TEXT if limit.kind is str else NONE_SENTINEL


def flatten_config(config: SimConfig) -> dict:
    """{name: value} with None as its row's "not set" value (the launcher writes exactly this).
    A feed auto ('auto', 'auto:F': a text in a float field) is two parameters, as the cam node's:
    feed_plan 'auto' and feed_m_min F (or not set: the task's)."""
    from hexa_cam.feed_plan import auto_feed

    out = {}
    for key, value in config.to_dict().items():
        if key == 'feed_m_min':
            auto, value = auto_feed(value)
            out['feed_plan'] = 'auto' if auto else 'programmed'
        if isinstance(value, dict):
            for sub, v in value.items():
                out[f'{key}.{sub}'] = v
        else:
            out[key] = _unset(SIM_LIMITS[key]) if value is None else value
    return out


def unflatten_config(values: dict) -> SimConfig:
    """The SimConfig of the node's parameter values (its own, expected_nodes and frame_prefix, left out)."""
    doc = {}
    optional = {f for f, v in SimConfig().to_dict().items() if v is None}
    values = {k: v for k, v in values.items() if k not in (EXPECTED_NODES.name, FRAME_PREFIX.name)}
    auto = values.pop('feed_plan', 'programmed') == 'auto'
    for name, value in values.items():
        if '.' in name:
            key, sub = name.split('.', 1)
            doc.setdefault(key, {})[sub] = value
        elif name in optional and value == _unset(SIM_LIMITS[name]):
            doc[name] = None
        else:
            doc[name] = value
    if auto:  # SimConfig's feed auto: 'auto' under the task's F, 'auto:F' under F
        cap = doc.get('feed_m_min')
        doc['feed_m_min'] = 'auto' if cap is None else f'auto:{cap:g}' if float(f'{cap:g}') == cap else f'auto:{cap!r}'
    return SimConfig.from_dict(doc)


class ErrorsWriter:
    """The errors topic's sensor_msgs/JointState as bytes: a message serialized once by rclpy (its
    frame, the five names, five positions, no velocity or effort), whose stamp and positions are
    packed in per tick, one struct.pack (building and publishing a message object costs about
    three times a raw publish). Units are the caller's: metres."""

    _SEC, _NSEC = 0x1EADBEEF, 0x2BADCAFE  # sentinels located in the template (nanosec < 1e9)
    _POS = (1.0625, -2.125, 3.25, -4.5, 5.75)

    def __init__(self, frame_id: str) -> None:
        probe = JointState(name=list(ERROR_NAMES), position=list(self._POS))
        probe.header.frame_id = frame_id
        probe.header.stamp.sec, probe.header.stamp.nanosec = self._SEC, self._NSEC
        data = conversions.serialized(probe)  # exactly the message's length
        at = data.index(struct.pack('<iI', self._SEC, self._NSEC))  # little-endian CDR (x86, arm)
        ap = data.index(struct.pack('<5d', *self._POS))
        self._struct = struct.Struct(f'<{at}siI{ap - at - 8}s5d{len(data) - ap - 40}s')
        self._head, self._mid, self._tail = data[:at], data[at + 8 : ap], data[ap + 40 :]

    def write(self, stamp_ns: int, values_m) -> bytes:
        sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
        return self._struct.pack(self._head, sec, nanosec, self._mid, *values_m, self._tail)


class Evaluator(Node):
    PARAMS = config_specs()  # --help lists them (hexa_ros.runtime.node_main)

    def __init__(self, **kwargs):
        super().__init__('evaluator', **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        values = declare_all(self, node_specs())
        expected = values[EXPECTED_NODES.name] or []  # an empty YAML list reads as unset (None)
        self.config = unflatten_config(values)
        self.prep = prepare(self.config)
        self.n_ticks = self.prep.n_ticks
        self.streams = TickStreams()
        self.live = LiveEvaluation(self.prep)
        self.status = None  # the plant's last /hexa/status (tick grid, final counts)
        self.stall = None  # the plant's status while it reports 'stalled'
        self.summary = None
        self.result = None
        self.abort = None  # the controller's abort (/hexa/abort), if one
        self._broken = False  # ticks the live evaluation refused: left to the final one
        self.watch = NodeWatch(n for n in expected if n and n != self.get_name())
        self._pub_config = self.create_publisher(String, topics.CONFIG, qos.TABLE)
        self._pub_summary = self.create_publisher(String, topics.SUMMARY, qos.STATUS)
        self._pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.DIAGNOSTICS)
        self._pub_errors = self.create_publisher(JointState, topics.ERRORS, qos.OBSERVED)
        self._write_errors = ErrorsWriter(values[FRAME_PREFIX.name] + conversions.BASE_FRAME)
        self._pub_config.publish(String(data=json.dumps(config_document(self.config))))  # + contract version
        streams = [
            (PoseStamped, topics.TOOL_POSE),
            (JointState, topics.TRUE_JOINT_STATES),
            (JointState, topics.JOINT_STATES),
        ]  # + set-points: the servos' following error
        streams += [(JointTrajectory, topics.axis_setpoint(i)) for i in topics.AXES]
        self._streams_in = BatchReader(self)
        for msg_type, name in streams:
            self._streams_in.subscribe(msg_type, name, qos.OBSERVER)
        self.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS)
        self.create_subscription(String, topics.ABORT, self._on_abort, qos.TABLE)
        steady = RclClock(clock_type=ClockType.STEADY_TIME)
        self._timer = create_timer(self, DIAG_PERIOD_S, self._diagnose, clock=steady)
        self._eval_timer = create_timer(self, EVAL_PERIOD_S, self._evaluate, clock=steady)
        self._take_timer = create_timer(self, TAKE_PERIOD_S, self._take, clock=steady)

    def _take(self) -> None:
        add = self.streams.add
        if self._streams_in.take_all(lambda name, data, _received_ns: add(name, data)):
            self._maybe_finish()

    def destroy_node(self):
        self._streams_in.destroy()
        return super().destroy_node()

    def _on_status(self, msg: String) -> None:
        doc = json.loads(msg.data)
        if self.status is None or self.status.get('state') != 'done':
            self.status = doc
            stall = doc if doc.get('state') == 'stalled' else None
            changed = (stall is None) != (self.stall is None)
            self.stall = stall
            if changed and self.summary is None:  # said at once, not at the next report
                self._diagnose()
        self._maybe_finish()

    def _on_abort(self, msg: String) -> None:
        doc = json.loads(msg.data)
        if self.abort is None or doc.get('tick', 0) < self.abort.get('tick', 0):  # the first to trip
            doc.pop('node', None)
            self.abort = doc
        self._maybe_finish()

    def _ticks(self, stamps=None):
        st = self.status
        return self.streams.ticks(
            int(st['T_s_ns']),
            int(st['t0_ns']),
            self.prep.follower.n_per_block,
            self.config.T_p_s,
            self.config.T_s_s,
            stamps=stamps,
            every_tick=stamps is None and st.get('mode', 'lockstep') == 'lockstep',
        )

    def _publish_errors(self, rows) -> None:
        write, publish = self._write_errors.write, self._pub_errors.publish
        for stamp, values in zip(rows.stamps_ns.tolist(), rows.values_m.tolist()):
            publish(write(stamp, values))

    def _evaluate(self) -> None:
        """The ticks completed since the last call: their errors out on the errors topic."""
        st = self.status
        if self.summary is not None or st is None or 't0_ns' not in st or self.streams.duplicates or self._broken:
            return
        T_s_ns = int(st['T_s_ns'])
        stamps = ready_stamps(
            self.streams.pose,
            self.streams.sampled,
            self.live.next_stamp(int(st['t0_ns']), T_s_ns),
            T_s_ns,
            every_tick=st.get('mode', 'lockstep') == 'lockstep',
        )
        if not stamps:
            return
        try:
            rows = self.live.advance(self._ticks(stamps), stamps)
        except (BagError, MetricsError):  # bad ticks (non-finite): the final evaluation says it, once
            self._broken = True
            return
        self._publish_errors(rows)

    def _maybe_finish(self) -> None:
        st = self.status
        if self.summary is not None or st is None or st.get('state') != 'done':
            return
        aborted = bool(st.get('ended_by'))
        if aborted and self.abort is None:
            return  # the abort is on its way (another topic: no order between them)
        n, blocks = st['n_ticks'], self.prep.follower.n_blocks + 1  # + the end marker
        if aborted:  # the follower published as far as the clock went: the blocks up to tick n
            blocks = min(blocks, n // self.prep.follower.n_per_block + 1)
        if (
            len(self.streams.pose) < n
            or len(self.streams.sampled) < n
            or len(self.streams.measured) < n + 1
            or any(self.streams.blocks[i] < blocks for i in topics.AXES)
        ):
            return
        try:
            ticks = self._ticks()
            errors, summary, rows = self.live.finish(ticks, self.streams.stamps(), aborted=aborted)
        except (BagError, MetricsError) as exc:  # published, so the launcher can name it
            self.summary = False
            self._pub_summary.publish(String(data=json.dumps({'error': f'evaluator: {exc}'})))
            self._publish_diag({}, (DiagnosticStatus.ERROR, f'evaluator: {exc}'), final=True)
            return
        self._publish_errors(rows)
        self.result = RunResult.from_status(
            self.config, ticks, errors, summary, st, 0.0, task_feed_m_min(self.prep.task)
        )
        self.result.abort = self.abort
        # feed auto: the plan's programmed vs planned feed and cycle time, and the simulated feed
        # (what hexa sim reports: hexa_eval.runner._plan_report)
        self.result.feed_plan = _plan_report(self.prep, *_cut_path(self.prep, ticks.t_s, ticks.position_mm))
        self.result.controller = self.prep.profile.summary()
        self.summary = summary if summary is not None else False
        k = (np.asarray(self.streams.stamps(), dtype=np.int64) - int(st['t0_ns'])) // int(st['T_s_ns'])
        doc = {
            'summary': None if summary is None else summary.to_dict(),
            'abort': self.abort,
            'result': self.result.to_dict(),
            'n_ticks': int(len(ticks.t_s)),
            'config': self.config.to_dict(),
            'ticks_planned': self.result.ticks_planned,
            'ticks': k.tolist() if st.get('mode') == 'realtime' else None,
        }
        final = {} if summary is None else summary.to_dict()
        if self.abort is not None:
            final['aborted'] = self.abort
        if st.get('mode') == 'realtime':
            final.update(
                missed_cycles=self.result.missed_cycles_total, missed_cycle_share=self.result.missed_cycle_share
            )
        self._publish_diag(final, self._health(running_metrics(summary, self.live.tolerance_um)), final=True)
        # the summary ends the run (the launcher stops every process on it): the final diagnostics
        # (volatile) must have reached their readers first, or a reader of a short run sees none
        self._pub_diag.wait_for_all_acked(Duration(seconds=FINAL_DIAGNOSTICS_ACK_S))
        self._pub_summary.publish(String(data=json.dumps(doc)))

    def _health(self, metrics: dict) -> tuple:
        level, message = health(metrics, abort=self.abort, stall=self.stall, dead=tuple(self.watch.dead))
        return LEVELS[level], message

    def _diagnose(self) -> None:
        """Live diagnostics: the running metrics of the cutting ticks evaluated so far, and the
        level they, the plant's status and the graph give."""
        if self.summary is not None:
            return
        mine = self.get_namespace()
        self.watch.update(name for name, ns in self.get_node_names_and_namespaces() if ns == mine)
        metrics = self.live.running()
        self._publish_diag(metrics, self._health(metrics), final=False)

    def _publish_diag(self, values: dict, verdict: tuple, final: bool) -> None:
        level, said = verdict
        what = 'run summary' if final else f'live, {self.live.n_evaluated} of {self.n_ticks} ticks'
        st = DiagnosticStatus(level=level, name='hexa/evaluator', hardware_id='hexa', message=f'{what}: {said}')
        st.values = [KeyValue(key=k, value=json.dumps(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        # stamped with the last tick evaluated: the run's own time, whatever the mode
        last = self.live.stamps[-1] if self.live.stamps else 0
        arr.header.stamp = conversions.time_msg(last)
        self._pub_diag.publish(arr)


def main(argv=None) -> int:
    return node_main(Evaluator, argv)


if __name__ == '__main__':
    raise SystemExit(main())
