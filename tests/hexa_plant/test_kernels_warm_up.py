"""Set-up compiles every numba kernel a run uses: after hexa_eval.kernel_warm_up.warm_up
in one process, a run in a new process (hexa sim, every error on / off, PID servo) loads every
kernel it calls from the cache and compiles none."""

import json
import os
import subprocess
import sys
from pathlib import Path

SHORT_LINE = str(Path(__file__).parents[1] / 'ros' / 'short_line.yaml')

WARM_UP = """
import json
from hexa_eval.kernel_warm_up import warm_up
print(json.dumps(warm_up()))
"""

RUNS = """
import json, sys
from hexa_eval import polyline_kernel
from hexa_eval.runner import SimConfig, simulate
from hexa_plant import kernels
from hexa_plant.errors import ErrorModel
base = SimConfig(task=sys.argv[1])
for config in (base, base.replace(errors=ErrorModel.off()), base.replace(servo='pid')):
    simulate(config)
simulate(base.replace(servo='pid', axis_model='second_order'))
simulate(base.replace(controller='linuxcnc'))
from hexa_cnc import tp_kernels
report = {**kernels.kernel_report(kernels), **kernels.kernel_report(polyline_kernel)}
print(json.dumps({**report, **kernels.kernel_report(tp_kernels)}))
"""

PLANT_KERNELS = {'ikp', 'motion', 'newton', 'quaternions', 'first_order_axes', 'second_order_axes'}
POLYLINE_KERNELS = {'deviation_in_window', 'deviation_from_table'}
CHECK_KERNELS = {'measures'}
TP_KERNELS = {'run_cycles'}  # the linuxcnc profile's planner


def run(code, cache_dir, *args):
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(cache_dir)}
    out = subprocess.run([sys.executable, '-c', code, *args], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_a_run_after_warm_up_compiles_no_kernel(tmp_path):
    cold = run(WARM_UP, tmp_path)
    assert set(cold) == PLANT_KERNELS | POLYLINE_KERNELS | CHECK_KERNELS | TP_KERNELS
    assert set(cold.values()) == {'compiled'}  # an empty cache: every kernel compiled here
    indexes = {p.name.split('-')[0] for p in tmp_path.glob('*/*.nbi')}
    assert (
        {f'kernels.{k}' for k in PLANT_KERNELS}
        | {f'polyline_kernel.{k}' for k in POLYLINE_KERNELS}
        | {f'check_kernels.{k}' for k in CHECK_KERNELS}
        | {f'tp_kernels.{k}' for k in TP_KERNELS}
    ) <= indexes

    runs = run(RUNS, tmp_path, SHORT_LINE)
    used = {k for k, v in runs.items() if v != 'unused'}
    assert used >= PLANT_KERNELS | {'deviation_in_window'} | TP_KERNELS  # what the runs call
    assert {k: v for k, v in runs.items() if k in used} == dict.fromkeys(used, 'cached')
