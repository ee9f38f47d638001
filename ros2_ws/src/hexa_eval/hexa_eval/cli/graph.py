"""`hexa run` (the node graph) and `hexa analyze` (a run's metrics again from its bag).

Both print the table and JSON of `hexa sim` (hexa_eval.cli.simulate.print_result); a realtime run adds
a line with its missed servo cycles. A failed node or an unusable bag is one line on stderr
and exit code 2 (a HexaError, printed by hexa_eval.cli.main); Ctrl-C stops every node cleanly (the bag is
closed and valid) and exits 130.
"""

from __future__ import annotations

import signal
from pathlib import Path

from hexa_eval.cli.options import add_sim_options, check_dir, sim_config
from hexa_eval.cli.progress import progress_bar
from hexa_eval.cli.simulate import EXIT_ABORTED, print_result
from hexa_eval.exceptions import UsageError
from hexa_ros.topics import DEFAULT_NAMESPACE


def _replacements(items) -> dict[str, str]:
    out = {}
    for item in items or ():
        node, sep, target = item.partition('=')
        if not sep or not node or '/' not in target:
            raise UsageError(f'--replace {item}: expected NODE=PACKAGE/EXECUTABLE (e.g. servo=my_pkg/my_servo)')
        out[node] = target
    return out


def check_bag(path) -> None:
    """--bag: a new directory in a writable parent, checked before any node starts (the recorder
    would otherwise fail only once the graph runs)."""
    from hexa_eval.inputs import InputError, check_new_dir

    try:
        check_new_dir('--bag', path)
    except InputError as exc:
        raise UsageError(f'--bag {path}: {exc.why}') from None


def check_namespace(namespace: str) -> str:
    """--namespace: a ROS namespace (hexa_ros.topics.namespace_problem), checked before any node
    starts; its absolute form."""
    from hexa_ros.topics import absolute_namespace, namespace_problem

    why = namespace_problem(namespace)
    if why is not None:
        raise UsageError(f'--namespace {namespace}: not a ROS namespace: {why}')
    return absolute_namespace(namespace)


def check_frame_prefix(prefix: str) -> str:
    """--frame-prefix: what the nodes' frame_prefix parameter accepts, checked before any node starts."""
    from hexa_eval.graph.plan import frame_prefix_problem

    why = frame_prefix_problem(prefix)
    if why is not None:
        raise UsageError(why)
    return prefix


def print_timing(result, args) -> None:
    """The realtime footer: missed servo cycles (JSON: missed_cycles, missed_cycle_share)."""
    if args.json or getattr(result, 'mode', 'lockstep') != 'realtime':
        return
    cycles = 6 * result.ticks_planned
    print(
        f'realtime: {result.missed_cycles_total} of {cycles} servo cycles missed '
        f'({100.0 * result.missed_cycle_share:.2f} %: command late or absent when the plant applied its tick, '
        f'or tick skipped by the plant: {result.plant_skipped})'
    )


def cmd_run(args) -> int:
    config = sim_config(args)
    replace = _replacements(args.replace)
    namespace = check_namespace(args.namespace)
    frame_prefix = check_frame_prefix(args.frame_prefix)
    if args.bag is not None:
        check_bag(args.bag)
    if args.keep is not None:
        check_dir('--keep', args.keep)
    from hexa_eval.graph.launcher import run_graph
    from hexa_ros.runtime import StopFlag

    stop = StopFlag()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with progress_bar(f'{config.task} through the node graph') as progress:
            result = run_graph(
                config,
                mode=args.mode,
                composed=args.composed,
                bag_dir=None if args.bag is None else Path(args.bag),
                replace=replace,
                progress=progress,
                stop_flag=stop,
                executor=args.executor,
                keep_dir=args.keep,
                viz=not args.no_viz,
                namespace=namespace,
                frame_prefix=frame_prefix,
            )
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    kind = 'composed' if args.composed else 'processes'
    print_result(result, args, title=f'{config.task} on {config.machine}: node graph ({args.mode}, {kind})')
    print_timing(result, args)
    if args.bag and not args.json:
        print(f'bag: {args.bag}')
    if args.keep and not args.json:
        logs = '' if args.composed else ', node logs logs/<node>.log'  # composed: one process, this one
        print(f'kept: {args.keep} (parameter files <node>.yaml{logs})')
    return EXIT_ABORTED if result.aborted else 0


def cmd_analyze(args) -> int:
    """The run's metrics from its bag; exit 1 when the run did not finish (killed, or the bag
    truncated by a crash): the metrics then cover every complete tick, and one line on stderr
    says up to which (JSON: complete false, last_tick, truncated)."""
    import sys

    from hexa_eval.bag import analyze_bag
    from hexa_eval.cli.progress import progress_bar

    with progress_bar('reading the bag') as progress:
        result = analyze_bag(Path(args.bag), partial=True, progress=progress)
    partial = result.partial
    title = f'{result.config.task} on {result.config.machine}: from {args.bag}'
    if partial is not None:
        title += f' (did not finish: ticks 0..{partial.last_tick} of {partial.ticks_planned})'
    print_result(result, args, title=title)
    print_timing(result, args)
    if partial is not None:
        print(partial.line(args.bag), file=sys.stderr)
        return 1
    return EXIT_ABORTED if result.aborted else 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        'run',
        help='run the ROS 2 node graph (one process per node, or composed)',
        description='Start cam, path_follower, six servos, plant, evaluator (and the '
        'recorder with --bag), each as its own process by the executable the ament '
        'index names (source ros2_ws/install/setup.bash), or all in one process with '
        '--composed; print the same table and JSON as hexa sim.',
    )
    add_sim_options(p)
    p.add_argument(
        '--mode',
        choices=('lockstep', 'realtime'),
        default='lockstep',
        help='lockstep: /clock advances when every node has answered (deterministic, the '
        'default); realtime: wall-clock timers, missed cycles counted',
    )
    p.add_argument('--composed', action='store_true', help='all nodes in one process on one executor')
    p.add_argument(
        '--namespace',
        metavar='NS',
        default=DEFAULT_NAMESPACE,
        help='ROS namespace of every node and topic (default %(default)s: /hexa/...; lock-step /clock '
        'is NS/clock): two runs in two namespaces share one ROS domain',
    )
    p.add_argument(
        '--frame-prefix',
        metavar='P',
        default='',
        help="prefix of the machine's frame ids (base, platform, tool), as robot_state_publisher's "
        'frame_prefix: m2/ gives m2/base ... to a second machine in the domain, whose /tf would otherwise '
        "name the first one's frames (default '')",
    )
    p.add_argument('--bag', metavar='DIR', help='record every topic into a new rosbag2 bag (MCAP) there')
    p.add_argument(
        '--keep',
        metavar='DIR',
        help='keep the generated parameter files (DIR/<node>.yaml) and node logs (DIR/logs/<node>.log) '
        'there (created if missing; files of the same names are overwritten)',
    )
    p.add_argument(
        '--replace',
        action='append',
        metavar='NODE=PKG/EXE',
        help='run another executable for a node (servo replaces all six), e.g. servo=my_pkg/servo',
    )
    p.add_argument(
        '--executor',
        choices=('events', 'single', 'multi'),
        default=None,
        help='rclpy executor every node spins on (default events; $HEXA_EXECUTOR)',
    )
    p.add_argument(
        '--no-viz', action='store_true', help='leave out the visualizer (the machine as markers for a 3-D view)'
    )
    p.set_defaults(func=cmd_run)

    p = subparsers.add_parser(
        'analyze',
        help="a run's metrics again from its bag alone",
        description='Recompute the metrics of a `hexa run --bag` run from the bag: '
        'the SimConfig, tick grid and every tick come from the recorded topics.',
    )
    p.add_argument('bag', help='bag directory written by hexa run --bag')
    p.add_argument('--json', action='store_true', help='print one JSON object instead of the table')
    p.set_defaults(func=cmd_analyze)
