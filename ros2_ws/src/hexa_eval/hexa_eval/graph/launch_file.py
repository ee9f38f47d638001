"""The launch file a ROS 2 user starts the graph with, and its per-node parameter files, from the
node plan `hexa run` uses (hexa_eval.graph.plan.node_plan), so the two cannot drift apart:

    ros2 launch hexa_eval hexa.launch.yaml [namespace:=m2] [config_dir:=DIR] [log_level:=debug]

They hold the default run (`hexa run`: the paper line on the paper machine, lock-step, no bag):
one node entry per process the launcher starts, with the package, executable and node name the
plan gives, the namespace (launch argument ``namespace``, default ``hexa``) and its parameters
from ``$(var config_dir)/<node>.yaml`` (default: ``$(find-pkg-share hexa_eval)/config``, installed
by setup.py). Every remapping and ROS argument the launcher passes (plan.ros_args) is carried over.
The parameter files key their parameters by ``/**`` (every node that loads the file, whatever its
namespace), as launch_ros does for its own.

`make docs` (``python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval``) writes
launch/hexa.launch.yaml and config/<node>.yaml; tests/hexa_eval/test_launch_file.py fails when the
committed files are not what the plan gives.

launch_ros is not on PyPI, so the file cannot be launched here; :func:`schema_errors` checks it
against the YAML launch format as its parsers read it: ros2/launch launch_yaml (one root key
``launch``, a list of entities, each a dict with one key, the entity type; every key of an entity
must be read or the parse fails) and the actions' ``parse`` methods (launch.actions
DeclareLaunchArgument ``arg``, SetEnvironmentVariable ``set_env``, launch_ros.actions.Node ``node``,
which adds ExecuteProcess's keys).
"""

from __future__ import annotations

import copy
import re
import sys
from pathlib import Path

import yaml

PACKAGE = 'hexa_eval'
LAUNCH_FILE = 'launch/hexa.launch.yaml'
CONFIG_DIR = 'config'
NAMESPACE = 'hexa'  # hexa run's default --namespace (relative: the launch makes it /hexa)

HEADER = (
    '# Generated from hexa_eval.graph.plan by `make docs` (python -m hexa_eval.graph.launch_file '
    'ros2_ws/src/hexa_eval):\n# do not edit; tests/hexa_eval/test_launch_file.py fails when it differs from the plan.\n'
)

ARGS = [
    {
        'name': 'namespace',
        'default': NAMESPACE,
        'description': "the machine's namespace, without a leading slash (m2: /m2): every node, and every "
        'hexa topic (relative), under it',
    },
    {
        'name': 'config_dir',
        'default': f'$(find-pkg-share {PACKAGE})/{CONFIG_DIR}',
        'description': "the folder of the nodes' parameter files <node>.yaml: the default run's, installed "
        'with hexa_eval, or your own (e.g. those `hexa run --keep DIR` kept, run with the same namespace)',
    },
    {'name': 'log_level', 'default': 'info', 'description': "every node's log level (debug, info, warn, error)"},
]

# The launcher's environment for a lock-step run (graph.launcher._run_processes): the nodes yield
# to the one publishing (hexa_ros.runtime.apply_scheduling). The nodes apply the loopback-only DDS
# defaults themselves (hexa_ros.env.apply_loopback_defaults).
ENV = [{'name': 'HEXA_SCHED', 'value': 'batch'}]

_NS_MARK = 'HEXA_NAMESPACE_MARK'  # the namespace the plan's ROS arguments are made with, then $(var namespace)


def _ns_var(text: str) -> str:
    return text.replace(_NS_MARK, '$(var namespace)')


def default_plan():
    """The node plan of `hexa run` with every default: what the launch file starts."""
    from hexa_eval.graph.plan import node_plan
    from hexa_eval.runner import SimConfig

    return node_plan(SimConfig(), mode='lockstep', bag_dir=None)


def _plan_ros_args(spec) -> list[str]:
    """plan.ros_args for this node, with marks for its parameters file and its namespace (a plan
    whose nodes carry a namespace names it in the remappings: /clock into the namespace)."""
    from hexa_eval.graph.plan import ros_args

    if hasattr(spec, 'namespace'):
        spec = copy.copy(spec)
        spec.namespace = '/' + _NS_MARK
    return ros_args(spec, Path('@PARAMS@'))


def _node_entity(spec) -> dict:
    """One launch_ros node entry: what the launcher's command line for the node says, in launch keys."""
    argv = _plan_ros_args(spec)
    if argv[:1] != ['--ros-args']:
        raise ValueError(f'{spec.name}: plan.ros_args does not start with --ros-args: {argv}')
    remaps, rest = [], []
    i = 1
    while i < len(argv):
        flag = argv[i]
        if flag in ('-r', '--remap') and i + 1 < len(argv):
            src, sep, dst = argv[i + 1].partition(':=')
            if not sep:
                raise ValueError(f'{spec.name}: remapping {argv[i + 1]!r} has no :=')
            if src == '__node':
                if dst != spec.name:
                    raise ValueError(f'{spec.name}: plan.ros_args names the node {dst!r}')
            elif src != '__ns':  # the namespace is the launch argument
                remaps.append({'from': src, 'to': _ns_var(dst)})
            i += 2
        elif flag == '--params-file' and i + 1 < len(argv):
            i += 2
        else:
            rest.append(_ns_var(flag))
            i += 1
    node = {
        'pkg': spec.package,
        'exec': spec.executable,
        'name': spec.name,
        'namespace': '$(var namespace)',
        'output': 'screen',
        'ros_args': ' '.join(['--log-level', '$(var log_level)', *rest]),
        'param': [{'from': f'$(var config_dir)/{spec.name}.yaml'}],
    }
    if remaps:
        node['remap'] = remaps
    return {'node': node}


def launch_document(specs) -> dict:
    """The launch file as the YAML launch format's tree."""
    entities = [{'arg': dict(a)} for a in ARGS]
    entities += [{'set_env': dict(e)} for e in ENV]
    entities += [_node_entity(s) for s in specs]
    return {'launch': entities}


def params_text(spec) -> str:
    """A node's parameter file: its plan parameters under ``/**`` (ROS 2 parameters file format)."""
    body = yaml.safe_dump({'/**': {'ros__parameters': spec.params}}, sort_keys=True, default_flow_style=False)
    return HEADER + f'# {spec.package}/{spec.executable} as node {spec.name}\n' + body


def render(specs=None) -> dict[str, str]:
    """Every generated file, by its path relative to the hexa_eval package folder."""
    specs = default_plan() if specs is None else specs
    doc = launch_document(specs)
    errors = schema_errors(doc)
    if errors:
        raise ValueError(f'{LAUNCH_FILE}: not a valid launch file: {errors[0]}')
    out = {LAUNCH_FILE: HEADER + yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, width=100)}
    for s in specs:
        out[f'{CONFIG_DIR}/{s.name}.yaml'] = params_text(s)
    return out


def differences(package_dir: Path, files: dict[str, str] | None = None) -> list[str]:
    """What differs between the package folder and the plan: one line per file to write or remove."""
    files = render() if files is None else files
    out = []
    for rel, text in files.items():
        path = package_dir / rel
        if not path.is_file():
            out.append(f'{rel}: missing')
        elif path.read_text() != text:
            out.append(f'{rel}: differs from the plan')
    for path in sorted((package_dir / CONFIG_DIR).glob('*.yaml')):
        if f'{CONFIG_DIR}/{path.name}' not in files:
            out.append(f'{CONFIG_DIR}/{path.name}: no node of the plan')
    return out


def write(package_dir: Path) -> list[str]:
    """Write the generated files into package_dir; a parameter file of no planned node is removed.
    Returns one line per file written or removed."""
    files = render()
    done = []
    for rel, text in files.items():
        path = package_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
            done.append(f'{path}: written')
    for path in sorted((package_dir / CONFIG_DIR).glob('*.yaml')):
        if f'{CONFIG_DIR}/{path.name}' not in files:
            path.unlink()
            done.append(f'{path}: removed (no node of the plan)')
    return done


# -- the YAML launch format ---------------------------------------------------------------------
# The keys each entity's parse() reads (required, optional); an unread key fails the parse
# (launch_yaml Entity.assert_entity_completely_parsed). 'if'/'unless': Action.parse.
_CONDITION = {'if', 'unless'}
_PROCESS = {
    'cwd', 'name', 'on_exit', 'launch-prefix', 'output', 'respawn', 'respawn_max_retries', 'respawn_delay',
    'sigkill_timeout', 'sigterm_timeout', 'shell', 'emulate_tty', 'env',
}  # fmt: skip
ENTITIES = {
    'arg': ({'name'}, {'default', 'description', 'choice'} | _CONDITION),
    'let': ({'name', 'value'}, _CONDITION),
    'set_env': ({'name', 'value'}, _CONDITION),
    'node': (
        {'exec'},
        {'pkg', 'name', 'namespace', 'args', 'ros_args', 'exec_name', 'node-name', 'remap', 'param'}
        | _PROCESS
        | _CONDITION,
    ),
}
# Keys holding a list of sub-entities (dicts), and the keys each of those must have (param: _param_errors).
_LISTS = {('arg', 'choice'): {'value'}, ('node', 'remap'): {'from', 'to'}, ('node', 'env'): {'name', 'value'}}
_NOT_STR = {'respawn', 'shell', 'emulate_tty', 'respawn_max_retries', 'respawn_delay', 'sigkill_timeout',
            'sigterm_timeout'}  # fmt: skip
# Substitutions: launch's and launch_ros's (expose_substitution)
SUBSTITUTIONS = {
    'var', 'env', 'find-pkg-share', 'find-pkg-prefix', 'find-exec', 'exec-in-pkg', 'command', 'eval', 'anon',
    'dirname', 'filename', 'not', 'and', 'or', 'equals', 'not-equals', 'param', 'launch_log_dir', 'log_dir',
}  # fmt: skip
_SUBST = re.compile(r'\$\(([^\s()]+)((?:\s+[^()\s]+)*)\s*\)')


def _substitution_errors(where: str, text: str, declared: set[str]) -> list[str]:
    out = []
    for m in _SUBST.finditer(text):
        kind, args = m.group(1), m.group(2).split()
        if kind not in SUBSTITUTIONS:
            out.append(f'{where}: unknown substitution $({kind})')
        elif kind == 'var' and (len(args) != 1 or args[0] not in declared):
            out.append(f'{where}: $(var {" ".join(args)}) names no launch argument declared before it')
        elif kind in ('find-pkg-share', 'find-pkg-prefix') and len(args) != 1:
            out.append(f'{where}: $({kind}) takes one package name')
    if text.count('$(') != len(_SUBST.findall(text)):
        out.append(f'{where}: a $( without its closing )')
    return out


def _param_errors(where: str, items, declared: set[str]) -> list[str]:
    """A node's ``param`` list: each ``from: FILE`` alone, or ``name`` with ``value`` or nested ``param``."""
    if not isinstance(items, list) or not items or not all(isinstance(p, dict) for p in items):
        return [f'{where}: expected a list of dictionaries']
    out = []
    for j, p in enumerate(items):
        here = f'{where}[{j}]'
        if 'from' in p:
            if set(p) - {'from', 'allow_substs'}:
                out.append(f'{here}: from excludes {sorted(set(p) - {"from", "allow_substs"})}')
            elif not isinstance(p['from'], str):
                out.append(f'{here}.from: expected a string')
            else:
                out += _substitution_errors(f'{here}.from', p['from'], declared)
        elif 'name' in p:
            if ('value' in p) == ('param' in p) or set(p) - {'name', 'value', 'param', 'type'}:
                out.append(f'{here}: expected name with value or with nested param')
            elif 'param' in p:
                out += _param_errors(f'{here}.param', p['param'], declared)
        else:
            out.append(f'{here}: param needs from or name')
    return out


def schema_errors(doc) -> list[str]:
    """What the YAML launch parsers would refuse in doc (a loaded launch file); [] when it parses."""
    if not isinstance(doc, dict) or len(doc) != 1:
        return ['expected one root key']
    (root, entities), = doc.items()  # fmt: skip
    if root != 'launch':
        return [f'root {root!r}: expected launch']
    if not isinstance(entities, list):
        return ['launch: expected a list of entities']
    out, declared = [], set()
    for i, entity in enumerate(entities):
        if not isinstance(entity, dict) or len(entity) != 1:
            out.append(f'launch[{i}]: an entity is a dictionary with one key, its type')
            continue
        (kind, body), = entity.items()  # fmt: skip
        where = f'launch[{i}].{kind}'
        if kind not in ENTITIES:
            out.append(f'{where}: unknown entity type')
            continue
        if not isinstance(body, dict):
            out.append(f'{where}: expected a dictionary of attributes')
            continue
        required, optional = ENTITIES[kind]
        out += [f'{where}: missing {k}' for k in sorted(required - set(body))]
        out += [f'{where}: unexpected key {k}' for k in sorted(set(body) - required - optional)]
        for key, value in body.items():
            if key not in required | optional:
                continue  # said above
            if (kind, key) in _LISTS:
                need = _LISTS[kind, key]
                if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
                    out.append(f'{where}.{key}: expected a list of dictionaries')
                    continue
                for j, v in enumerate(value):
                    if set(v) != need:
                        out.append(f'{where}.{key}[{j}]: expected exactly the keys {sorted(need)}')
                    for k, text in v.items():
                        if not isinstance(text, str):
                            out.append(f'{where}.{key}[{j}].{k}: expected a string')
                        else:
                            out += _substitution_errors(f'{where}.{key}[{j}].{k}', text, declared)
            elif kind == 'node' and key == 'param':
                out += _param_errors(f'{where}.param', value, declared)
            elif key not in _NOT_STR:
                if not isinstance(value, str):
                    out.append(f'{where}.{key}: expected a string, got {type(value).__name__}')
                else:
                    out += _substitution_errors(f'{where}.{key}', value, declared)
        if kind in ('arg', 'let') and isinstance(body.get('name'), str):
            declared.add(body['name'])
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m hexa_eval.graph.launch_file ros2_ws/src/hexa_eval', file=sys.stderr)
        return 2
    package_dir = Path(args[0])
    if not (package_dir / 'package.xml').is_file():
        print(f'{package_dir}: not the hexa_eval package folder (no package.xml)', file=sys.stderr)
        return 2
    try:
        changed = write(package_dir)
    except (OSError, ValueError) as exc:
        print(f'{package_dir}: {exc}', file=sys.stderr)
        return 2
    for line in changed:
        print(line)
    if not changed:
        print(f'{package_dir}/{LAUNCH_FILE} and {CONFIG_DIR}/: up to date')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
