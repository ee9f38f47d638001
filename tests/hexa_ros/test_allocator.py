"""The allocator settings do what they are for: numpy temporaries stop page-faulting."""
import subprocess
import sys

import pytest

PROBE = r'''
import resource, sys
import numpy as np
from hexa_ros.allocator import tune_allocator
if sys.argv[1] == "tuned":
    assert tune_allocator() and tune_allocator()      # once per process; idempotent
x = np.ones(100_000)
def work():                  # four 800 kB temporaries alive at once, then all freed
    a, b, c = x * 2.0, x * 3.0, x * 4.0
    return float((a + b + c).sum())
for _ in range(5):
    work()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(200):
    work()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
'''


def faults(mode):
    out = subprocess.run([sys.executable, '-c', PROBE, mode], check=True, capture_output=True, text=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc malloc only')
def test_tuned_processes_reuse_freed_memory_instead_of_faulting_fresh_pages():
    default, tuned = faults('default'), faults('tuned')
    # glibc defaults: the freed 3.2 MB heap top exceeds the adapted trim threshold and goes back
    # to the kernel, so each pass faults its pages in again
    assert default > 10_000
    assert tuned < 100
