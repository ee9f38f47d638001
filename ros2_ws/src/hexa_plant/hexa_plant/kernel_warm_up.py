"""Compile hexa_plant's numba kernels before a run needs them (set-up, the plant's start-up).

Apart from hexa_plant.kernels because it drives the kernels through the modules that call
them (kinematics, fkp, plant_model), which import kernels: inside kernels.py it would close
an import circle.
"""

from __future__ import annotations

import numpy as np

from hexa_plant import kernels
from hexa_plant.actuator import AxisLimits
from hexa_plant.config import load_machine
from hexa_plant.errors import ErrorModel
from hexa_plant.fkp import newton_fkp
from hexa_plant.kernels import kernel_report
from hexa_plant.kinematics import ikp as ikp_of
from hexa_plant.kinematics import quaternions_from_matrices
from hexa_plant.plant_model import Plant


def warm_up() -> dict[str, str]:
    """Run every kernel of hexa_plant.kernels once, on one pose of the built-in paper machine, through
    the functions that call it in a run (kinematics.ikp and quaternions_from_matrices,
    fkp.newton_fkp, plant_model.Plant.move): numba compiles each for exactly the argument types
    (dtype, layout, read-only flags) a run passes and writes it to its cache (__pycache__ next to
    kernels.py, or NUMBA_CACHE_DIR), so the next process only loads it. Cold, this costs ~13 s;
    `make build` runs it, and the plant node before it reports ready. Returns kernel_report."""
    machine = load_machine('paper')
    p, R = np.array(machine.home_mm, dtype=float)[None], np.eye(3)[None]
    ikp_of(machine, np.repeat(p, 2, axis=0), np.repeat(R, 2, axis=0))  # a stack: one pose skips the kernel
    lengths = ikp_of(machine, p, R)
    newton_fkp(machine, lengths, p, R)
    quaternions_from_matrices(R)
    # the plant's axes and sensors with every error on, and its true (perturbed) machine
    plant = Plant(machine, ErrorModel(), 0, 0.001, start_position_mm=p[0], start_R=R[0], initial_lengths_mm=lengths[0])
    plant.move(lengths, np.zeros_like(lengths))
    # a velocity drive's axes, first and second order
    for model in ('first_order', 'second_order'):
        Plant(
            machine,
            ErrorModel(),
            0,
            0.001,
            start_position_mm=p[0],
            start_R=R[0],
            initial_lengths_mm=lengths[0],
            command_interface='velocity',
            axis=AxisLimits(axis_model=model),
        ).move(lengths, np.zeros_like(lengths))
    newton_fkp(plant.true_machine, lengths, p, R)
    return kernel_report(kernels)
