"""The launch file and per-node parameter files in share/hexa_eval: what the node plan of `hexa run`
gives (a change of the plan is a difference `make docs` rewrites), valid YAML launch format by the
keys launch_yaml and launch_ros's Node.parse read, installed by colcon, and a node started with the
command line launch_ros builds from its entry comes up under the namespace with the file's values."""

import copy
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from hexa_eval.graph import launch_file
from hexa_eval.graph.plan import NodeSpec, executable_path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_DIR = ROOT / 'ros2_ws' / 'src' / 'hexa_eval'
INSTALL = ROOT / 'ros2_ws' / 'install'


@pytest.fixture(scope='module')
def committed():
    doc = yaml.safe_load((PACKAGE_DIR / launch_file.LAUNCH_FILE).read_text())
    return doc


def nodes(doc) -> list[dict]:
    return [e['node'] for e in doc['launch'] if 'node' in e]


def test_the_committed_files_are_what_the_plan_gives():
    assert launch_file.differences(PACKAGE_DIR) == [], 'launch file or config/ differ from the plan: run `make docs`'


def test_every_process_of_hexa_run_is_a_node_of_the_launch_file_with_its_parameters(committed):
    plan = launch_file.default_plan()
    core = ['cam', 'path_follower', *[f'servo_{i}' for i in range(1, 7)], 'plant', 'evaluator']
    assert [s.name for s in plan if s.name in core] == core  # and any node the plan adds
    entries = nodes(committed)
    assert [(n['pkg'], n['exec'], n['name']) for n in entries] == [(s.package, s.executable, s.name) for s in plan]
    for n, spec in zip(entries, plan):
        assert n['namespace'] == '$(var namespace)'
        assert n['param'] == [{'from': f'$(var config_dir)/{spec.name}.yaml'}]
        doc = yaml.safe_load((PACKAGE_DIR / 'config' / f'{spec.name}.yaml').read_text())
        # the ROS 2 parameters file format, for every node whatever its namespace; the values exactly the plan's
        assert doc == {'/**': {'ros__parameters': spec.params}}
    from hexa_ros import topics

    # hexa run's default namespace (hexa_ros.topics.DEFAULT_NAMESPACE once topics are relative)
    assert launch_file.NAMESPACE == getattr(topics, 'DEFAULT_NAMESPACE', 'hexa') == 'hexa'
    args = {e['arg']['name']: e['arg'].get('default') for e in committed['launch'] if 'arg' in e}
    assert args == {'namespace': 'hexa', 'config_dir': '$(find-pkg-share hexa_eval)/config', 'log_level': 'info'}
    servo_3 = yaml.safe_load((PACKAGE_DIR / 'config' / 'servo_3.yaml').read_text())['/**']['ros__parameters']
    assert servo_3['axis'] == 3 and servo_3['mode'] == 'lockstep' and servo_3['use_sim_time'] is True


def test_a_change_of_the_plan_is_a_difference_and_make_docs_rewrites_it(tmp_path, monkeypatch):
    folder = tmp_path / 'hexa_eval'
    shutil.copytree(PACKAGE_DIR / 'launch', folder / 'launch')
    shutil.copytree(PACKAGE_DIR / 'config', folder / 'config')
    (folder / 'package.xml').write_text((PACKAGE_DIR / 'package.xml').read_text())
    assert launch_file.differences(folder) == []
    plan = launch_file.default_plan()
    renamed = [copy.deepcopy(s) for s in plan]
    by_name = {s.name: s for s in renamed}
    by_name['servo_1'].name = 'servo_x1'  # a node renamed, a parameter changed
    by_name['plant'].params['seed'] = 99
    monkeypatch.setattr(launch_file, 'default_plan', lambda: renamed)
    assert launch_file.differences(folder) == [
        'launch/hexa.launch.yaml: differs from the plan',
        'config/servo_x1.yaml: missing',
        'config/plant.yaml: differs from the plan',
        'config/servo_1.yaml: no node of the plan',
    ]
    assert launch_file.main([str(folder)]) == 0
    assert launch_file.differences(folder) == [] and not (folder / 'config' / 'servo_1.yaml').exists()
    assert 'seed: 99' in (folder / 'config' / 'plant.yaml').read_text()
    assert launch_file.main([str(tmp_path)]) == 2  # not the package folder


def test_a_remapping_the_launcher_passes_is_carried_into_the_launch_file_in_its_namespace():
    # plan.ros_args moves /clock into the node's namespace: the launch file into the argument's
    spec = NodeSpec('plant', 'hexa_plant', 'plant', {'seed': 1}, namespace='/hexa')
    doc = launch_file.launch_document([spec])
    node = doc['launch'][-1]['node']
    assert node['remap'] == [{'from': '/clock', 'to': '/$(var namespace)/clock'}]
    assert node['namespace'] == '$(var namespace)' and spec.namespace == '/hexa'
    assert launch_file.schema_errors(doc) == []


def test_the_launch_file_is_valid_yaml_launch_format(committed):
    assert launch_file.schema_errors(committed) == []
    assert (PACKAGE_DIR / launch_file.LAUNCH_FILE).read_text().startswith('# Generated from hexa_eval.graph.plan')


BAD = [
    ({'launch': [{'node': {'pkg': 'p', 'name': 'n'}}]}, 'launch[0].node: missing exec'),
    ({'launch': [{'node': {'exec': 'e', 'parameters': []}}]}, 'launch[0].node: unexpected key parameters'),
    ({'launch': [{'node': {'exec': 'e', 'namespace': 3}}]}, 'launch[0].node.namespace: expected a string, got int'),
    ({'launch': [{'node': {'exec': 'e', 'namespace': '$(var ns)'}}]}, 'launch[0].node.namespace: $(var ns) names no'),
    ({'launch': [{'node': {'exec': '$(find-pkg e)'}}]}, 'launch[0].node.exec: unknown substitution $(find-pkg)'),
    ({'launch': [{'node': {'exec': 'e', 'remap': [{'from': 'a'}]}}]}, 'launch[0].node.remap[0]: expected exactly'),
    ({'launch': [{'node': {'exec': 'e', 'param': [{'from': 'f', 'name': 'x'}]}}]}, 'launch[0].node.param[0]: from'),
    ({'launch': [{'node': {'exec': 'e'}, 'arg': {'name': 'a'}}]}, 'launch[0]: an entity is a dictionary with one key'),
    ({'launch': [{'include': {'file': 'f'}}]}, 'launch[0].include: unknown entity type'),
    ({'launch': [{'arg': {'default': 'x'}}]}, 'launch[0].arg: missing name'),
    ({'nodes': []}, "root 'nodes': expected launch"),
    ({'launch': [{'node': {'exec': 'e', 'name': '$(var a'}}]}, 'launch[0].node.name: a $( without its closing )'),
]


@pytest.mark.parametrize('doc, error', BAD)
def test_what_the_launch_parsers_refuse_is_an_error(doc, error):
    errors = launch_file.schema_errors(doc)
    assert len(errors) == 1 and errors[0].startswith(error), errors


def test_a_var_is_valid_only_after_its_arg():
    arg = {'arg': {'name': 'ns', 'default': 'hexa'}}
    node = {'node': {'exec': 'e', 'namespace': '$(var ns)'}}
    assert launch_file.schema_errors({'launch': [arg, node]}) == []
    assert len(launch_file.schema_errors({'launch': [node, arg]})) == 1


NODE_KEYS = sorted(launch_file.ENTITIES['node'][0] | launch_file.ENTITIES['node'][1])


@settings(max_examples=60, deadline=None)
@given(key=st.text(alphabet='abcdefghijklmnopqrstuvwxyz_-', min_size=1, max_size=12), which=st.integers(0, 9))
def test_any_key_a_node_parse_does_not_read_fails_the_launch_file(committed, key, which):
    doc = copy.deepcopy(committed)
    entry = nodes(doc)[which]
    entry[key] = 'x'
    errors = launch_file.schema_errors(doc)
    if key not in NODE_KEYS:
        assert errors == [f'launch[{which + 4}].node: unexpected key {key}']
    elif key in ('remap', 'param', 'env'):
        assert len(errors) == 1 and 'expected a list of dictionaries' in errors[0]
    elif key not in launch_file._NOT_STR:
        assert errors == []  # a string attribute the parser reads


# -- installed, and started the way launch_ros starts a node ------------------------------------
@pytest.fixture
def ament_index(monkeypatch):
    pkgs = ['hexa_common', 'hexa_ros', 'hexa_plant', 'hexa_cam', 'hexa_cnc', 'hexa_eval']
    prefixes = [str(INSTALL / p) for p in pkgs if (INSTALL / p).is_dir()]
    if len(prefixes) != len(pkgs):
        pytest.skip('ros2_ws not built: run `make build`')
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(prefixes))


def substitute(text: str, values: dict[str, str]) -> str:
    """$(var X) and $(find-pkg-share P), as launch and launch_ros expand them."""
    from ament_index_python.packages import get_package_share_directory

    text = re.sub(r'\$\(find-pkg-share (\S+)\)', lambda m: get_package_share_directory(m.group(1)), text)
    return re.sub(r'\$\(var (\S+)\)', lambda m: values[m.group(1)], text)


def launch_ros_command(doc, node: dict, overrides: dict[str, str]) -> list[str]:
    """The command launch_ros.actions.Node runs for a node entry: the package's executable, --ros-args
    and the entry's ros_args, then --ros-args with -r __node:=, --params-file per param, -r per
    remap and -r __ns:= (a relative namespace made absolute)."""
    values = {}
    for e in doc['launch']:
        if 'arg' in e:
            values[e['arg']['name']] = overrides.get(e['arg']['name'], substitute(e['arg']['default'], values))
    cmd = [str(executable_path(node['pkg'], node['exec']))]
    cmd += ['--ros-args', *substitute(node.get('ros_args', ''), values).split()]
    cmd += ['--ros-args', '-r', f'__node:={substitute(node["name"], values)}']
    for p in node['param']:
        cmd += ['--params-file', substitute(p['from'], values)]
    for r in node.get('remap', []):
        cmd += ['-r', f'{substitute(r["from"], values)}:={substitute(r["to"], values)}']
    ns = substitute(node['namespace'], values)
    return [*cmd, '-r', f'__ns:={ns if ns.startswith("/") else "/" + ns}']


def test_the_launch_file_and_parameter_files_are_installed_in_share(ament_index):
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory('hexa_eval'))
    assert (share / launch_file.LAUNCH_FILE).read_text() == (PACKAGE_DIR / launch_file.LAUNCH_FILE).read_text()
    names = sorted(p.name for p in (share / 'config').glob('*.yaml'))
    assert names == sorted(f'{s.name}.yaml' for s in launch_file.default_plan())
    assert (share / 'LICENSE').read_text() == (ROOT / 'LICENSE').read_text()


def test_a_node_started_as_launch_ros_starts_it_runs_under_the_namespace_with_the_file_s_parameters(
    ament_index, ros_context, committed
):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    entry = next(n for n in nodes(committed) if n['name'] == 'servo_3')
    cmd = launch_ros_command(committed, entry, {'namespace': 'm2'})
    assert cmd[-2:] == ['-r', '__ns:=/m2'] and cmd[1:4] == ['--ros-args', '--log-level', 'info']
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()), HEXA_SCHED='batch')
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    node = rclpy.create_node('launch_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        client = AsyncParameterClient(node, '/m2/servo_3')
        t_end = time.monotonic() + 60.0

        def up():
            return client.services_are_ready() and ('servo_3', '/m2') in node.get_node_names_and_namespaces()

        while not up() and time.monotonic() < t_end and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        assert up(), f'no node /m2/servo_3 with parameter services (exit {proc.poll()})'
        file = yaml.safe_load((PACKAGE_DIR / 'config' / 'servo_3.yaml').read_text())['/**']['ros__parameters']
        names = sorted(file)
        future = client.get_parameters(names)
        executor.spin_until_future_complete(future, timeout_sec=20.0)
        got = dict(zip(names, (parameter_value_to_python(v) for v in future.result().values)))
        assert got == file and got['axis'] == 3 and got['use_sim_time'] is True  # every value, exactly
    finally:
        executor.shutdown()
        node.destroy_node()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            proc.wait()
