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
    specs = {s.name: s for s in _node_params()[node]}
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
        if spec.unset is None:
            assert not row.nullable and (low, high) == (row.low, row.high), (node, name, low, high)
        else:  # ROS has no None: the range takes in the node's "not set", a value the row refuses
            assert row.nullable and row.problem(spec.unset) is not None, (node, name)
            assert (low, high) == (min(row.low, spec.unset), row.high), (node, name, low, high)
        assert spec.problem(row.high) is None and spec.problem(row.high * 1.001 + 1) is not None
        assert (spec.problem(row.low) is None) == (not row.low_open or row.low == spec.unset), (node, name)


def test_the_old_wider_ranges_are_gone():
    """The ranges issue 12 found: the plant took fkp_iterations up to 10^9, cam and follower the
    resolutions up to 10 mm, the evaluator any float up to 1e12."""
    params = _node_params()
    find = {n: {s.name: s for s in specs} for n, specs in params.items()}
    assert find['plant']['errors.fkp_iterations'].high == 30
    assert find['cam']['cad_resolution_mm'].high == 1.0
    assert find['path_follower']['setpoint_resolution_mm'].high == 1.0
    assert find['evaluator']['T_p_s'].high == 1.0 and find['evaluator']['errors.clock_jitter_s'].high == 1e-3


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
            'axis.velocity_gain_Ns_per_m:=500000.0',
        ],
        'plant: velocity_gain_Ns_per_m=500000.0: second-order axis: the velocity loop sampled at T_s = 0.001 s '
        'is unstable (spectral radius 1.589 >= 1): must be well below 2 motor_mass_kg / T_s = 4e+05',
    ),
    (
        'hexa_cam',
        'cam',
        ['-p', 'cad_resolution_mm:=10.0'],
        'cam: cad_resolution_mm=10.0: must be a finite number from 0 to 1 mm',
    ),
    (
        'hexa_cnc',
        'path_follower',
        'params-file',
        'path_follower: setpoint_resolution_mm=5.0: must be a finite number from 0 to 1 mm',
    ),
    ('hexa_cnc', 'servo', ['-p', 'kp_1_s:=300'], 'servo: kp_1_s=300: must be a double (write 1.0, not 1)'),
    (
        'hexa_eval',
        'evaluator',
        ['-p', 'T_c_s:=-0.5'],
        'evaluator: T_c_s=-0.5: must be a finite number from 1e-05 to 1 s, or -1.0 (not set)',
    ),
]


def test_a_node_started_with_a_refused_value_exits_2_with_one_line(tmp_path):
    from hexa_eval.graph.plan import executable_path
    from hexa_ros.env import fresh_domain_id, run_environment

    params_file = tmp_path / 'follower.yaml'
    params_file.write_text('path_follower:\n  ros__parameters:\n    setpoint_resolution_mm: 5.0\n')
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
