"""The streams of the hexa topic contract: one row per topic, what docs/topics.md's table is
generated from (hexa_eval.graph.contract renders it; `make docs` writes the file and
tests/hexa_eval/test_contract.py fails when the file and the code disagree).

A row names its topic by the hexa_ros.topics constant, its QoS by the hexa_ros.qos name (the
profile itself is rendered from hexa_ros.qos), its type as `package/Message`. The nodes built on
hexa_ros.sdk are checked against these rows from their live publishers and subscriptions.
No rclpy here: the launcher and the docs read it without a ROS context.
"""

from __future__ import annotations

from dataclasses import dataclass

from hexa_ros import topics


@dataclass(frozen=True)
class Stream:
    topic: str  # a topics constant; per-axis topics written with <i>
    msg_type: str  # package/Message
    writers: tuple[str, ...]  # node names (servo_i: each servo)
    readers: tuple[str, ...]
    qos: str  # a hexa_ros.qos profile name (REALTIME: qos.realtime_control in realtime mode)
    rate: str
    content: str  # units, stamp, meaning


def per_axis(topic_of) -> str:
    """A per-axis topic with its index written <i>."""
    return topic_of(0).replace('_0', '_<i>')


STREAMS = (
    Stream(topics.TASK, 'std_msgs/String', ('cam',), ('evaluator',), 'TABLE', 'once', 'JSON task document'),
    Stream(
        topics.NOMINAL_PATH,
        'nav_msgs/Path',
        ('cam',),
        ('plant', 'evaluator'),
        'TABLE',
        'once',
        'theoretical path at T_c (+ chord-error points): pose stamps = path time in integer ns from 0 '
        '(round(t*1e9)), positions m, quaternions, frame base; the plant seeds its FKP Newton from it (linear in '
        'position, orientation of the point at or before t) and starts at its first pose',
    ),
    Stream(
        topics.SETPOINTS,
        'trajectory_msgs/JointTrajectory',
        ('cam',),
        ('path_follower', 'plant'),
        'TABLE',
        'once',
        'leg_1..leg_6, points at k*T_p: positions m, velocities m/s, accelerations m/s^2 (nominal machine); '
        'the plant takes the start lengths from the first point and the run length, (points-1)*N ticks, from '
        'the count',
    ),
    Stream(
        per_axis(topics.axis_setpoint),
        'trajectory_msgs/JointTrajectory',
        ('path_follower',),
        ('servo_i',),
        'CONTROL',
        'per T_p',
        'one joint leg_i, N points (position m, velocity m/s; accelerations m/s^2 when the follower sends '
        'them), time_from_start u*T_s; header stamp = tick j*N; zero points = end of path. Block j is sent '
        "one T_p ahead (when the follower's timer fires for tick (j-1)*N; blocks 0 and 1 at tick 0)",
    ),
    Stream(
        per_axis(topics.axis_command),
        'sensor_msgs/JointState',
        ('servo_i',),
        ('plant',),
        'CONTROL',
        'per T_s',
        'leg_i position m, velocity m/s, stamp tick k; empty position = end (named abort instead of leg_i: '
        'the controller aborted the run at tick k)',
    ),
    Stream(
        topics.ABORT,
        'std_msgs/String',
        ('servo_i',),
        ('evaluator',),
        'TABLE',
        'at most once',
        'JSON {code, message, axis, value_mm, limit_mm, tick, t_s, node}: the controller stopped the run at '
        'tick (a following error, a tolerance); the axis node then answers that tick with the end marker, '
        'and the plant ends the run at the tick before',
    ),
    Stream(
        topics.JOINT_STATES,
        'sensor_msgs/JointState',
        ('plant',),
        ('servo_i', 'evaluator'),
        'CONTROL',
        'per T_s',
        'encoder readings m, leg_1..leg_6, stamp k (one extra at k = -1: the start lengths)',
    ),
    Stream(
        topics.TRUE_JOINT_STATES,
        'sensor_msgs/JointState',
        ('plant',),
        ('evaluator',),
        'CONTROL',
        'per T_s',
        'true lengths (m) at the sampling instant (position), after the drive (velocity field), stamp k',
    ),
    Stream(
        topics.TOOL_POSE,
        'geometry_msgs/PoseStamped',
        ('plant',),
        ('evaluator',),
        'CONTROL',
        'per T_s',
        'true tool pose (FKP, true machine), m + quaternion, frame base, stamp k. One message per tick, '
        'sent per T_p block: the N poses of block j go out together once its last tick is stepped (one '
        'stacked Newton call, the same bits as N single ones), right after /clock has left the block; plant '
        'parameter fkp_batch:=tick sends each with its tick',
    ),
    Stream(
        topics.MARKERS,
        'visualization_msgs/MarkerArray',
        ('visualizer',),
        ('bag', 'a 3-D view'),
        'OBSERVED',
        'rate_hz of sim time (25)',
        'the true machine at one tool pose per 1/rate_hz, metres, frame base (frame_prefix), stamp k: legs '
        '(cylinders, ns legs, ids 1-6), base_plate and platform_plate (closed line strips through the joints), '
        'joints (sphere list), tool (id 0 spindle from the plate centre, id 1 the tool point). The bag also '
        'gets /tf (base -> platform per tool pose) and /tf_static (platform -> tool) from the recorder',
    ),
    Stream(
        topics.CLOCK,
        'rosgraph_msgs/Clock',
        ('plant',),
        ('all',),
        'CLOCK',
        'per T_s',
        "lock-step only, remapped to <ns>/clock (rclpy's TimeSource reads it best-effort depth 1): tick k+1 "
        "published only after every input of tick k+1 that tick k produces (the servos' joint_states k), so "
        'the outputs only observers read (true joint states, tool poses) follow it; republished every 50 ms '
        'while waiting',
    ),
    Stream(
        topics.STATUS,
        'std_msgs/String',
        ('plant',),
        ('launcher', 'evaluator', 'servo_i (realtime)', 'path_follower (realtime)'),
        'STATUS',
        '4 Hz',
        "JSON {state: waiting/running/stalled/done, mode, tick, waiting_for (the plant's own start-up too: "
        'kernels, exact start pose), t0_ns, T_s_ns, n_ticks, fkp_fallbacks, ticks_timed, ticking_wall_s, '
        "startup_s, kernels_compiled, msolve_calls, msolve_s (the run's one msolve budget); realtime: "
        'missed_cycles {servo_i: n}, plant_skipped, ticks_planned}',
    ),
    Stream(
        topics.CONFIG, 'std_msgs/String', ('evaluator',), ('bag',), 'TABLE', 'once', 'JSON SimConfig (for hexa analyze)'
    ),
    Stream(
        topics.DIAGNOSTICS,
        'diagnostic_msgs/DiagnosticArray',
        ('evaluator',),
        ('anyone',),
        'DIAGNOSTICS',
        '2 Hz',
        'one status hexa/evaluator. Live: the running metrics of the cutting ticks evaluated so far as '
        'KeyValues, units in the keys (ticks_evaluated, cutting_ticks_evaluated, finish_um, dev_max_um = max '
        '‖δ‖, ez_abs_max_um = max |ε_z|, eps_max_um, within_tolerance, tolerance_um); then once the final '
        "summary (hexa sim's keys, aborted). Level: ERROR when the plant reports a stall or a node of the "
        'run (parameter expected_nodes) left the graph; WARN when the deviation is out of the tolerance '
        "tube (max ‖δ‖ > tolerance_um, the summary's within_tolerance) or the controller aborted the run; "
        'else OK; the message says why. Stamped with the last tick evaluated',
    ),
    Stream(
        topics.ERRORS,
        'sensor_msgs/JointState',
        ('evaluator',),
        ('anyone',),
        'OBSERVED',
        'per cutting T_s',
        "the paper's per-tick errors of each cutting tick (those the summary and the paper's figures take; "
        'lead moves and rapids are left out), stamp = the tick, frame base: names epsilon (|ε|), epsilon_z '
        '(ε_z), tangential (signed, + ahead), transverse, delta (‖δ‖ from the nominal curve), positions in m '
        '(the core µm / 1e6); NaN where unknown. Sent in batches as the evaluator evaluates, every 0.25 s, '
        'with CONTROL in both modes (no deadline: it is no control stream); PlotJuggler plots '
        'errors/<name>/position',
    ),
    Stream(
        topics.SUMMARY,
        'std_msgs/String',
        ('evaluator',),
        ('launcher',),
        'STATUS',
        'once',
        'JSON {summary, result, n_ticks, config, ticks_planned} or {error}',
    ),
    Stream(
        topics.RECORDER_STATUS,
        'std_msgs/String',
        ('recorder',),
        ('launcher',),
        'STATUS',
        'once',
        'JSON {state: closed, path, counts}',
    ),
)


def streams_of(node_kind: str) -> tuple[list[Stream], list[Stream]]:
    """(the streams node_kind writes, those it reads); a servo is 'servo_i'. Realtime-only reads
    are marked '(realtime)' in readers."""
    writes = [s for s in STREAMS if node_kind in s.writers]
    reads = [s for s in STREAMS if any(r.split(' ')[0] == node_kind for r in s.readers)]
    return writes, reads


def axis_topic(stream: Stream, axis: int) -> str:
    """The stream's topic for one axis (a per-axis topic) or the topic itself."""
    return stream.topic.replace('<i>', str(axis))
