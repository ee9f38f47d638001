"""docs/topics.md's generated parts, from the code: the QoS profiles (hexa_ros.qos), the streams
(hexa_ros.contract.STREAMS) and every node's parameters (each node's PARAMS).

The file keeps its prose; each generated part sits between two markers

    <!-- generated: NAME (make docs) -->
    ...
    <!-- end generated: NAME -->

and ``update(text)`` rewrites what is between them. `make docs` (``python -m
hexa_eval.graph.contract docs/topics.md``) writes the file; tests/hexa_eval/test_contract.py
fails when the file is not what update() makes of it, i.e. when the docs and the code disagree.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

BEGIN = '<!-- generated: {name} (make docs) -->'
END = '<!-- end generated: {name} -->'


def _cell(text) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def _history(profile) -> str:
    from rclpy.qos import HistoryPolicy

    if profile.history == HistoryPolicy.KEEP_ALL:
        return 'keep-all'
    return f'keep-last {profile.depth}'


def _policy(value) -> str:
    return value.name.lower().replace('_', ' ')


def qos_table() -> str:
    """Every named QoS of hexa_ros.qos, from the profiles themselves."""
    from hexa_ros import qos

    rows = [
        ('TABLE', qos.TABLE, 'tables published once: a node that starts late still receives them'),
        ('CONTROL', qos.CONTROL, 'lock-step control streams: the barrier waits for every stamped sample'),
        ('CLOCK', qos.CLOCK, "/clock in lock-step (rclpy's TimeSource subscribes best-effort depth 1)"),
        ('OBSERVED', qos.OBSERVED, 'per-tick streams only observers read (markers, errors), in both modes'),
        ('STATUS', qos.STATUS, 'status and summaries'),
        ('DIAGNOSTICS', qos.DIAGNOSTICS, 'live metrics'),
        ('OBSERVER', qos.OBSERVER, 'what the evaluator and the recorder read with'),
    ]
    out = ['| QoS | reliability | durability | history | deadline | use |', '|---|---|---|---|---|---|']
    for name, p, use in rows:
        alias = ' (= CONTROL)' if name != 'CONTROL' and p == qos.CONTROL else ''
        out.append(
            f'| {name}{alias} | {_policy(p.reliability)} | {_policy(p.durability)} | {_history(p)} | none | {use} |'
        )
    period_s = 1.0
    reader, writer = qos.realtime_control(period_s), qos.realtime_control(period_s, writer=True)
    deadline = reader.deadline.nanoseconds / 1e9 / period_s
    out.append(
        f'| REALTIME | {_policy(reader.reliability)} | {_policy(reader.durability)} | {_history(reader)} '
        f'(subscription), {_history(writer)} (publisher) | {deadline:g} periods | realtime mode, in place of '
        'CONTROL (hexa_ros.qos.realtime_control): a reliable writer resends only what it holds |'
    )
    return '\n'.join(out)


def streams_table() -> str:
    from hexa_ros.contract import STREAMS

    out = ['| topic | type | from -> to | QoS | rate | content, stamp |', '|---|---|---|---|---|---|']
    for s in STREAMS:
        qos_name = f'{s.qos} (realtime: REALTIME)' if s.qos == 'CONTROL' else s.qos
        route = f'{", ".join(s.writers)} -> {", ".join(s.readers)}'
        out.append(f'| {s.topic} | {s.msg_type} | {route} | {qos_name} | {s.rate} | {_cell(s.content)} |')
    return '\n'.join(out)


def node_params() -> list[tuple[str, str, list]]:
    """(node, executable, its ParamSpec rows) of every hexa node, in the node plan's order."""
    from hexa_cam import cam_node
    from hexa_cnc import path_follower_node, servo_node
    from hexa_eval.nodes import evaluator_node, recorder_node
    from hexa_plant import plant_node, visualizer_node

    return [
        ('cam', 'hexa_cam/cam', list(cam_node.PARAMS)),
        ('path_follower', 'hexa_cnc/path_follower', list(path_follower_node.PARAMS)),
        ('servo_1 .. servo_6', 'hexa_cnc/servo', list(servo_node.PARAMS)),
        ('plant', 'hexa_plant/plant', list(plant_node.PARAMS)),
        ('evaluator', 'hexa_eval/evaluator', list(evaluator_node.node_specs())),
        ('recorder', 'hexa_eval/recorder', list(recorder_node.PARAMS)),
        ('visualizer', 'hexa_plant/visualizer', list(visualizer_node.PARAMS)),
    ]


def _type(spec) -> str:
    from hexa_ros.params import type_name

    return type_name(spec)  # the ROS type, as --help and `ros2 param describe` name it


def _range(spec) -> str:
    from hexa_ros.params import range_text

    return range_text(spec)


def params_tables() -> str:
    out = []
    for node, exe, specs in node_params():
        out += [
            f'### {node} ({exe})',
            '',
            '| parameter (SI) | type | default | range | meaning |',
            '|---|---|---|---|---|',
        ]
        for s in specs:
            unset = f' ({s.unset!r}: not set)' if s.unset is not None and '(' not in s.description else ''
            out.append(
                f'| {s.name} | {_type(s)} | {_cell(repr(s.default))} | {_cell(_range(s))} | '
                f'{_cell(s.description)}{unset} |'
            )
        out.append('')
    return '\n'.join(out).rstrip('\n')


def parts() -> dict[str, str]:
    return {'qos': qos_table(), 'streams': streams_table(), 'parameters': params_tables()}


def update(text: str) -> str:
    """The text with every generated part rewritten from the code; ValueError when a part's markers
    are missing."""
    for name, body in parts().items():
        begin, end = BEGIN.format(name=name), END.format(name=name)
        pattern = re.compile(re.escape(begin) + r'\n.*?' + re.escape(end), re.DOTALL)
        if not pattern.search(text):
            raise ValueError(f'no generated part {name!r}: expected the lines {begin} ... {end}')
        text = pattern.sub(lambda _: f'{begin}\n{body}\n{end}', text)
    return text


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m hexa_eval.graph.contract docs/topics.md', file=sys.stderr)
        return 2
    path = Path(args[0])
    try:
        text = path.read_text()
        new = update(text)
    except (OSError, ValueError) as exc:
        print(f'{path}: {exc}', file=sys.stderr)
        return 2
    if new != text:
        path.write_text(new)
        print(f'{path}: updated')
    else:
        print(f'{path}: up to date')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
