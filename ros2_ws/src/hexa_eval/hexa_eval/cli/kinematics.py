"""`hexa ikp` and `hexa fkp`: the kinematics of one pose or one set of leg lengths at the prompt."""

from __future__ import annotations

import json
import math

import numpy as np

from hexa_eval.exceptions import UsageError

#: A pose coordinate or a leg length beyond this (10 m) is no hexapod's: refused before solving.
MAX_COORDINATE_MM = 1e4


#: Rotation vectors beyond this (rad) wrap around: refused as a typo.
MAX_ROTATION_RAD = 100.0


ORIENTATION_HELP = (
    'orientation as a rotation vector rx ry rz in radians (axis times angle, base frame; '
    'the platform rotation R = exp([r]x); 0 0 0 is the tool axis along +z)'
)


# -- kinematics ------------------------------------------------------------------------------
def cmd_ikp(args) -> int:
    from hexa_plant.config import load_machine
    from hexa_plant.kinematics import ikp, joint_angles

    machine = load_machine(args.machine)
    pose = np.array(args.pose, dtype=float)
    if (
        not np.all(np.isfinite(pose))
        or np.any(np.abs(pose[:3]) > MAX_COORDINATE_MM)
        or np.any(np.abs(pose[3:]) > MAX_ROTATION_RAD)
    ):
        raise UsageError(
            f'--pose {" ".join(f"{v:g}" for v in args.pose)}: expected finite x y z within '
            f'±{MAX_COORDINATE_MM:g} mm and a rotation vector within ±{MAX_ROTATION_RAD:g} rad'
        )
    lengths = ikp(machine, pose[:3], pose[3:])[0]
    base, plat = joint_angles(machine, pose[:3], pose[3:])
    if args.json:
        print(
            json.dumps(
                {
                    'machine': machine.name,
                    'pose': pose.tolist(),
                    'lengths_mm': lengths.tolist(),
                    'base_joint_deg': np.degrees(base[0]).tolist(),
                    'platform_joint_deg': np.degrees(plat[0]).tolist(),
                }
            )
        )
    else:
        from hexa_eval.report import format_number, render_table

        rows = [
            [
                str(i + 1),
                format_number(l, decimals=6),
                format_number(math.degrees(base[0, i]), decimals=2),
                format_number(math.degrees(plat[0, i]), decimals=2),
            ]
            for i, l in enumerate(lengths)
        ]
        print(
            render_table(
                ['leg', 'length (mm)', 'base joint angle (deg)', 'platform joint angle (deg)'],
                rows,
                title=f'machine {machine.name}; pose x y z = {pose[0]:.6f} {pose[1]:.6f} {pose[2]:.6f} mm, '
                f'rotation vector = {pose[3]:.6g} {pose[4]:.6g} {pose[5]:.6g} rad',
            ),
            end='',
        )
    return 0


def cmd_fkp(args) -> int:
    from scipy.spatial.transform import Rotation

    from hexa_plant.config import load_machine
    from hexa_plant.fkp import exact_fkp

    machine = load_machine(args.machine)
    lengths = np.array(args.lengths, dtype=float)
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0) or np.any(lengths > MAX_COORDINATE_MM):
        raise UsageError(
            f'--lengths {" ".join(f"{v:g}" for v in args.lengths)}: six finite leg lengths '
            f'> 0 and at most {MAX_COORDINATE_MM:g} mm expected'
        )
    poses = exact_fkp(machine, lengths, machine.home_mm, np.eye(3))
    rows = [
        {
            'position_mm': p.position_mm.tolist(),
            'rotvec_rad': Rotation.from_matrix(p.R).as_rotvec().tolist(),
            'residual_mm': float(p.residual_mm),
        }
        for p in poses
    ]
    if args.json:
        print(json.dumps({'machine': machine.name, 'lengths_mm': lengths.tolist(), 'solutions': rows}))
    else:
        from hexa_eval.report import format_number, render_table

        mm = lambda v: format_number(v, decimals=6)
        cells = [
            [str(i + 1), *map(mm, r['position_mm']), *map(mm, r['rotvec_rad']), format_number(r['residual_mm'], sig=2)]
            for i, r in enumerate(rows)
        ]
        print(
            render_table(
                ['mode', 'x (mm)', 'y (mm)', 'z (mm)', 'rx (rad)', 'ry (rad)', 'rz (rad)', 'residual (mm)'],
                cells,
                title=f'machine {machine.name}: {len(rows)} real assembly modes (closest to home first)',
            ),
            end='',
        )
    return 0


def register(sub) -> None:
    p = sub.add_parser('ikp', help='leg lengths of a pose', description='Inverse kinematics. ' + ORIENTATION_HELP)
    p.add_argument('--machine', default='paper')
    p.add_argument(
        '--pose',
        type=float,
        nargs=6,
        required=True,
        metavar=('X', 'Y', 'Z', 'RX', 'RY', 'RZ'),
        help='tool point in mm and ' + ORIENTATION_HELP,
    )
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=cmd_ikp)

    p = sub.add_parser(
        'fkp',
        help='every real pose of six leg lengths (exact, msolve)',
        description='Forward kinematics by the exact three-point model (msolve): every real '
        'assembly mode, closest to the machine home first; orientations as rotation vectors (rad).',
    )
    p.add_argument('--machine', default='paper')
    p.add_argument('--lengths', type=float, nargs=6, required=True, metavar='L')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=cmd_fkp)
