"""Every node parameter that is a configuration field is its core limit row (one source per limit),
and a node started with a value its row refuses exits 2 with one line naming node, parameter and rule.

The rows: hexa_common.limits (SimConfig, PidGains, AxisLimits) and hexa_plant.errors.LIMITS
(ErrorModel), the ones --set, the CLI options and sweep fields check."""

import os
import subprocess

import pytest

from hexa_cam.feed_plan import FEED_PLAN_LIMIT
from hexa_common.limits import AXIS_LIMITS, GAIN_LIMITS, PLANT_LIMITS, SIM_LIMITS
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_ros.params import field_name, parameter_name, to_si

TABLES = {'': SIM_LIMITS, 'errors': ERROR_LIMITS, 'gains': GAIN_LIMITS, 'axis': AXIS_LIMITS}


def _node_params():
    from hexa_cam import cam_node
    from hexa_cnc import path_follower_node, servo_node
    from hexa_eval.nodes import evaluator_node, recorder_node
    from hexa_plant import plant_node, visualizer_node

    return {
        'visualizer': visualizer_node.PARAMS,
        'plant': plant_node.PARAMS,
        'cam': cam_node.PARAMS,
        'path_follower': path_follower_node.PARAMS,
        'servo': servo_node.PARAMS,
        'evaluator': evaluator_node.config_specs(),
        'recorder': recorder_node.PARAMS,
    }


#: Which rows each node must declare: (table prefix, field names); every row of a table when None.
EXPECTED = {
    'plant': [
        ('', ('machine', 'seed', 'T_p_s', 'T_s_s', 'servo')),
        ('', PLANT_LIMITS),  # command_interface, fkp: the plant's own rows (no SimConfig field yet)
        ('errors', None),
        ('axis', None),
    ],
    'cam': [
        ('', ('task', 'interpreter', 'ini', 'machine', 'feed_m_min', 'T_p_s', 'T_c_s', 'chord_mm', 'derivatives')),
        ('', {'cad_resolution_mm': ERROR_LIMITS['cad_resolution_mm']}),
        # feed auto: the plan's own row, and the machine it is planned on (a machine row)
        ('', {'feed_plan': FEED_PLAN_LIMIT, 'plan_machine': SIM_LIMITS['controller_machine']}),
    ],
    'path_follower': [
        ('', ('order', 'T_p_s', 'T_s_s', 'accel_max_mm_s2', 'controller', 'servo')),
        ('', ('task', 'interpreter', 'ini', 'machine', 'feed_m_min')),  # a Cartesian planner's task
        ('', {'setpoint_resolution_mm': ERROR_LIMITS['setpoint_resolution_mm']}),
        ('', GAIN_LIMITS),
    ],
    'servo': [('', ('servo', 'T_p_s', 'T_s_s', 'controller')), ('', GAIN_LIMITS)],
    'evaluator': [('', None), ('errors', None), ('gains', None), ('axis', None), ('', {'feed_plan': FEED_PLAN_LIMIT})],
    'recorder': [],
    'visualizer': [('', ('machine', 'seed')), ('errors', ('oa_max_mm', 'cb_max_mm'))],
}
#: The nodes' own numeric parameters, which are no configuration field (and so have no row).
NODE_OWN = {
    'plant': {'expected_readers', 'expected_observers', 'watchdog_s'},
    'servo': {'axis', 'contract_version'},
    'path_follower': {'contract_version'},
    'visualizer': {'rate_hz'},
}


def _expected_rows(node):
    rows = {}
    for prefix, fields in EXPECTED[node]:
        if isinstance(fields, dict):  # a row of another table under a top-level name
            rows.update({f'{prefix}.{f}' if prefix else f: row for f, row in fields.items()})
            continue
        table = TABLES[prefix]
        for f in table if fields is None else fields:
            rows[f'{prefix}.{f}' if prefix else f] = table[f]
    return rows


@pytest.mark.parametrize('node', sorted(EXPECTED))
def test_every_declared_range_is_its_core_limit_row(node):
    specs = {s.key: s for s in _node_params()[node]}  # by core field (the parameter: its SI name)
    rows = _expected_rows(node)
    missing = sorted(set(rows) - set(specs))
    assert not missing, f'{node}: rows without a parameter: {missing}'
    for name, spec in specs.items():
        numeric = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
        if name not in rows:
            # a numeric parameter with a range of its own must be declared the node's own, and a
            # name that is a configuration field must come from its row
            field = name.rpartition('.')[2]
            assert not (numeric and name not in NODE_OWN.get(node, set())), f'{node}: {name} has no row'
            assert spec.limit is None and not any(field in t for t in TABLES.values()), (node, name)
            continue
        row = rows[name]
        assert spec.limit is row, (node, name)
        d = spec.descriptor()
        assert isinstance(spec.default, row.kind), (node, name, spec.default)
        if row.choices is not None:
            assert spec.choices == row.choices and not d.floating_point_range and not d.integer_range
            continue
        if row.kind is str:
            continue
        declared = d.floating_point_range if row.kind is float else d.integer_range
        assert len(declared) == 1, (node, name)
        low, high = declared[0].from_value, declared[0].to_value
        si_low, si_high = to_si(name, float(row.low)), to_si(name, float(row.high))  # the SI range
        if spec.unset is None:
            assert not row.nullable and (low, high) == (si_low, si_high), (node, name, low, high)
        else:  # ROS has no None: the range takes in the node's "not set", a value the row refuses
            assert row.nullable and row.problem(spec.unset) is not None, (node, name)
            assert (low, high) == (min(si_low, spec.unset), si_high), (node, name, low, high)
        assert spec.problem(si_high) is None and spec.problem(spec.ros(row.high * 1.001 + 1)) is not None
        assert (spec.problem(si_low) is None) == (not row.low_open or row.low == spec.unset), (node, name)
        assert spec.core(si_high) == row.high and spec.core(si_low) == row.low, (node, name)


def test_the_old_wider_ranges_are_gone():
    """The ranges issue 12 found: the plant took fkp_iterations up to 10^9, cam and follower the
    resolutions up to 10 mm, the evaluator any float up to 1e12."""
    params = _node_params()
    find = {n: {s.key: s for s in specs} for n, specs in params.items()}
    assert find['plant']['errors.fkp_iterations'].high == 30
    assert find['cam']['cad_resolution_mm'].high == 1e-3  # SI: 1 mm
    assert find['path_follower']['setpoint_resolution_mm'].high == 1e-3
    assert find['evaluator']['T_p_s'].high == 1.0 and find['evaluator']['errors.clock_jitter_s'].high == 1e-3


@pytest.mark.parametrize('node', sorted(EXPECTED))
def test_every_parameter_name_is_lower_case_and_si(node):
    """REP 103 at the boundary: no capital, no mm, µm or m/min in a parameter name; each name is
    its field's (hexa_ros.params.SI_PARAMETERS) and back."""
    for spec in _node_params()[node]:
        assert spec.name == spec.name.lower(), (node, spec.name)
        leaf = spec.name.rpartition('.')[2]
        assert not leaf.endswith(('_mm', '_um', '_mm_s', '_mm_s2', '_m_min')) and '_mm_' not in leaf, spec.name
        assert parameter_name(spec.key) == spec.name and field_name(spec.name) == spec.key


# -- a node started with a refused value ---------------------------------------------------------
CASES = [  # (package, executable, --ros-args, what the one line says)
    (
        'hexa_plant',
        'plant',
        ['-p', 'errors.fkp_iterations:=1000000000'],
        'plant: errors.fkp_iterations=1000000000: must be a whole number from 0 to 30',
    ),
    (
        'hexa_plant',
        'plant',
        ['-p', 'axis.tau_s:=0.0'],  # inside ROS' closed range, refused by the row
        'plant: axis.tau_s=0.0: must be a finite number greater than 0 and at most 1 s',
    ),
    (
        'hexa_plant',
        'plant',
        ['-p', 'errors.sensor_max_m:=0.002'],  # 2 mm: the row's 1 mm, in metres
        'plant: errors.sensor_max_m=0.002: must be a finite number from 0 to 0.001 m',
    ),
    (
        'hexa_plant',
        'plant',
        ['-p', 'command_interface:=torque'],
        "plant: command_interface='torque': must be one of position, velocity, or '' (not set)",
    ),
    (
        'hexa_plant',
        'plant',
        ['-p', 'fkp:=newtonn'],
        "plant: fkp='newtonn': unknown solver 'newtonn' (known: 'exact', 'newton', 'tracking', "
        "or 'module.path:ClassName')",
    ),
    (
        'hexa_plant',
        'plant',
        [
            '-p',
            'command_interface:=velocity',
            '-p',
            'axis.axis_model:=second_order',
            '-p',
            'axis.velocity_gain_ns_per_m:=500000.0',
        ],
        'plant: axis.velocity_gain_ns_per_m=500000.0: second-order axis: the velocity loop sampled at T_s = 0.001 s '
        'is unstable (spectral radius 1.589 >= 1): must be well below 2 motor_mass_kg / T_s = 4e+05',
    ),
    (
        'hexa_cam',
        'cam',
        ['-p', 'cad_resolution_m:=0.01'],
        'cam: cad_resolution_m=0.01: must be a finite number from 0 to 0.001 m',
    ),
    (
        'hexa_cnc',
        'path_follower',
        'params-file',
        'path_follower: setpoint_resolution_m=0.005: must be a finite number from 0 to 0.001 m',
    ),
    (  # issue 17: this ended in an rclpy traceback, exit 1
        'hexa_cnc',
        'path_follower',
        ['-p', 'tp_s:=5.0'],
        'path_follower: tp_s=5.0: must be a finite number from 1e-05 to 1 s',
    ),
    (  # the old name would be ignored by rclpy: refused, naming the new one
        'hexa_cnc',
        'path_follower',
        ['-p', 'T_p_s:=0.02'],
        'path_follower: T_p_s=0.02: no such parameter: it is tp_s (contract 2: lower-case SI names)',
    ),
    (
        'hexa_cam',
        'cam',
        ['-p', 'chord_mm:=0.01'],
        'cam: chord_mm=0.01: no such parameter: it is chord_m, in m: chord_mm * 1/1000 (contract 2: lower-case SI '
        'names)',
    ),
    (
        'hexa_cam',
        'cam',
        ['-p', 'feed_m_s:=20.0'],  # 1200 m/min
        'cam: feed_m_s=20.0: must be a finite number from 1.66667e-05 to 16.6667 m/s, or 0.0 (not set)',
    ),
    ('hexa_cnc', 'servo', ['-p', 'kp_1_s:=300'], 'servo_1: kp_1_s=300: must be a double (write 1.0, not 1)'),
    (
        'hexa_cnc',
        'servo',
        ['-p', 'axis:=4', '-p', 'ts_s:=0.0'],
        'servo_4: ts_s=0.0: must be a finite number from 1e-06 to 1 s',
    ),
    (
        'hexa_eval',
        'evaluator',
        ['-p', 'tc_s:=-0.5'],
        'evaluator: tc_s=-0.5: must be a finite number from 1e-05 to 1 s, or -1.0 (not set)',
    ),
    (
        'hexa_eval',
        'evaluator',
        ['-p', 'tolerance_m:=2.0'],
        'evaluator: tolerance_m=2.0: must be a finite number from 0 to 1 m',
    ),
    (
        'hexa_plant',
        'plant',
        ['-p', 'frame_prefix:=m2'],
        "plant: frame_prefix='m2': must be '' or names (letters, digits, _; not starting with a digit) each "
        'followed by /, e.g. m2/, at most 200 characters',
    ),
]


def test_a_node_started_with_a_refused_value_exits_2_with_one_line(tmp_path):
    from hexa_eval.graph.plan import executable_path
    from hexa_ros.env import fresh_domain_id, run_environment

    params_file = tmp_path / 'follower.yaml'
    params_file.write_text('path_follower:\n  ros__parameters:\n    setpoint_resolution_m: 0.005\n')
    procs = []
    for package, exe, args, _ in CASES:  # all at once: each start costs ~1-2 s of imports
        ros_args = ['--params-file', str(params_file)] if args == 'params-file' else args
        env = run_environment(domain_id=fresh_domain_id())
        procs.append(
            subprocess.Popen(
                [str(executable_path(package, exe)), '--ros-args', *ros_args],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
    try:
        for proc, (_, exe, _, line) in zip(procs, CASES):
            out, err = proc.communicate(timeout=60)
            assert proc.returncode == 2, (exe, proc.returncode, err[-2000:])
            assert err.splitlines() == [line], (exe, err[-2000:])
            assert 'Traceback' not in out + err
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, 9)
                proc.wait()


# -- --help, names, and a set at run time --------------------------------------------------------
HELP = [
    ('hexa_cam', 'cam', 'cam_node'),
    ('hexa_cnc', 'path_follower', 'path_follower_node'),
    ('hexa_cnc', 'servo', 'servo_node'),
    ('hexa_plant', 'plant', 'plant_node'),
    ('hexa_eval', 'evaluator', 'evaluator_node'),
    ('hexa_eval', 'recorder', 'recorder_node'),
]


def test_help_on_every_node_executable_lists_its_parameters_without_starting_rclpy():
    """--help: exit 0, every parameter with its ROS type, default, SI range and meaning. It is
    answered before anything else: HEXA_SCHED=bogus (which node_main refuses, exit 2, before
    rclpy.init) does not get in its way."""
    from hexa_eval.graph.plan import executable_path
    from hexa_ros.env import fresh_domain_id, run_environment
    from hexa_ros.params import range_text, type_name

    params = _node_params()
    procs = []
    for package, exe, _ in HELP:
        env = dict(run_environment(domain_id=fresh_domain_id()), HEXA_SCHED='bogus')
        procs.append(
            subprocess.Popen(
                [str(executable_path(package, exe)), '--help'],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
    try:
        for proc, (_, exe, _) in zip(procs, HELP):
            out, err = proc.communicate(timeout=60)
            assert proc.returncode == 0 and err == '', (exe, proc.returncode, err[-2000:])
            assert out.startswith(f'usage: {exe} [--help] [--ros-args'), out[:200]
            lines = out.splitlines()
            for spec in params[exe]:
                rng = range_text(spec)
                head = f'  {spec.name} ({type_name(spec)}, default {spec.default!r}{", " + rng if rng else ""})'
                i = lines.index(head)  # ValueError: the parameter is missing
                assert lines[i + 1] == f'      {spec.description}', (exe, spec.name)
            assert len([ln for ln in lines if ln.startswith('  ') and not ln.startswith('      ')]) == len(params[exe])
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, 9)
                proc.wait()


def test_a_servo_is_servo_axis_in_its_namespace_and_refuses_a_set_like_at_start_up():
    """`ros2 run hexa_cnc servo --ros-args -p axis:=2 -r __ns:=/m2`: the node is /m2/servo_2, its
    topics /m2/axis_2/..., and a SetParameters request (what `ros2 param set` sends) is refused: out
    of range with the start-up line (node, parameter, value, range) and read-only; in range,
    read-only. The parameter keeps its value."""
    import rclpy
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter

    from hexa_eval.graph.plan import executable_path
    from hexa_eval.graph.watch import init_context
    from hexa_ros.env import apply_loopback_defaults, fresh_domain_id, run_environment
    from hexa_ros.params import READ_ONLY
    from hexa_ros.runtime import make_executor, spin_until

    domain = fresh_domain_id()
    env = run_environment(domain_id=domain)
    proc = subprocess.Popen(
        [str(executable_path('hexa_cnc', 'servo')), '--ros-args', '-p', 'axis:=2', '-r', '__ns:=/m2'],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    apply_loopback_defaults()
    ctx = init_context(domain)
    node = rclpy.create_node('probe', context=ctx)
    executor = make_executor(ctx)
    executor.add_node(node)
    try:
        setter = node.create_client(SetParameters, '/m2/servo_2/set_parameters')
        getter = node.create_client(GetParameters, '/m2/servo_2/get_parameters')
        assert setter.wait_for_service(timeout_sec=60.0), 'no /m2/servo_2/set_parameters'
        assert getter.wait_for_service(timeout_sec=10.0)

        def call(client, request):
            future = client.call_async(request)
            assert spin_until(executor, future.done, timeout_s=30.0)
            return future.result()

        request = SetParameters.Request()
        request.parameters = [
            Parameter('tp_s', value=5.0).to_parameter_msg(),
            Parameter('tp_s', value=0.02).to_parameter_msg(),
            Parameter('kp_1_s', value=300).to_parameter_msg(),
        ]
        results = call(setter, request).results
        tail = ': ' + READ_ONLY.replace('NAME', '{}')
        assert [r.successful for r in results] == [False, False, False]
        assert results[0].reason == 'servo_2: tp_s=5.0: must be a finite number from 1e-05 to 1 s' + tail.format('tp_s')
        assert results[1].reason == 'servo_2: tp_s=0.02' + tail.format('tp_s')
        assert results[2].reason == 'servo_2: kp_1_s=300: must be a double (write 1.0, not 1)' + tail.format('kp_1_s')
        got = call(getter, GetParameters.Request(names=['tp_s', 'axis']))
        assert [v.double_value for v in got.values[:1]] == [0.01] and got.values[1].integer_value == 2
        assert ('servo_2', '/m2') in node.get_node_names_and_namespaces()
        topics = {name for name, _ in node.get_topic_names_and_types()}
        assert {'/m2/axis_2/command', '/m2/axis_2/setpoint', '/m2/joint_states', '/m2/abort'} <= topics, topics
        assert not any(t.startswith('/hexa/') for t in topics)
        assert proc.poll() is None, proc.stdout.read()
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=ctx)
        proc.send_signal(2)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
            proc.wait()
