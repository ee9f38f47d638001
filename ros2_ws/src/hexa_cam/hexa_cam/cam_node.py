"""cam: the CAM stage as a node. Publishes once, reliable + transient_local:
/hexa/task (JSON task document), /hexa/nominal_path (theoretical path at T_c) and
/hexa/setpoints (actuator set-point table at k T_p, nominal machine, with rates).

Feed auto (feed_plan: auto, or the task's own ``feed: auto``): the task is retimed by
hexa_cam.feed_plan on plan_machine (the machine whose limits the legs must hold; hexa_eval.runner.prepare
plans on the run's machine too) before any table is made, so every topic carries the planned timing."""

from __future__ import annotations

import json

from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import String

from hexa_cam.feed_plan import FEED_PLAN_LIMIT, planned
from hexa_cam.setpoints import check_task, setpoint_table, theoretical_path
from hexa_cam.task import load_task
from hexa_common.limits import SIM_LIMITS
from hexa_common.timegrid import seconds_to_ns
from hexa_plant.config import load_machine
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_plant.kinematics import quaternions_from_matrices
from hexa_ros import conversions, qos, topics
from hexa_ros.params import FRAME_PREFIX, ParamSpec, declare_all
from hexa_ros.runtime import node_main
from hexa_ros.sim_time import setup_sim_time

# Ranges and checks are the core's limit rows (hexa_common.limits, hexa_plant.errors.LIMITS): the
# node accepts what `hexa sim --set` does. A row without a value (the task's own) has an unset value.
PARAMS = [
    ParamSpec.of('task', SIM_LIMITS['task'], 'paper-line', 'built-in task name or task/G-code file path'),
    ParamSpec.of('machine', SIM_LIMITS['machine'], 'paper', 'built-in machine name or machine YAML path'),
    ParamSpec.of('interpreter', SIM_LIMITS['interpreter'], 'hexa', 'G-code front end: hexa or linuxcnc'),
    ParamSpec.of('ini', SIM_LIMITS['ini'], None, "LinuxCNC INI of interpreter linuxcnc ('': none)", unset=''),
    ParamSpec.of(
        'feed_m_min', SIM_LIMITS['feed_m_min'], None, "feedrate override [m/s] (0: the task's own)", unset=0.0
    ),
    ParamSpec.of(
        'feed_plan',
        FEED_PLAN_LIMIT,
        'programmed',
        "programmed: the task's timing; auto: the highest feed the legs hold, never above feed_m_min (else the "
        "task's F); a task with feed: auto is planned either way",
    ),
    ParamSpec.of(
        'plan_machine',
        SIM_LIMITS['controller_machine'],
        None,
        "the machine whose leg limits the feed plan keeps ('': machine)",
        unset='',
    ),
    ParamSpec.of('T_p_s', SIM_LIMITS['T_p_s'], 0.010, 'path-following cycle T_p [s]'),
    ParamSpec.of(
        'T_c_s', SIM_LIMITS['T_c_s'], None, "CAM sampling period T_c [s] (0: the task's, else T_p)", unset=0.0
    ),
    ParamSpec.of('chord_mm', SIM_LIMITS['chord_mm'], None, "chord error E_c [m] (-1: the task's)", unset=-1.0),
    ParamSpec.of('derivatives', SIM_LIMITS['derivatives'], 'analytic', 'set-point rates'),
    ParamSpec.of(
        'cad_resolution_mm',
        ERROR_LIMITS['cad_resolution_mm'],
        1e-4,
        'CAD precision of the Cartesian points [m] (0: off)',
    ),
    FRAME_PREFIX,  # of the nominal path's frame
]


class Cam(Node):
    PARAMS = PARAMS  # --help lists them (hexa_ros.runtime.node_main)

    def __init__(self, **kwargs):
        super().__init__('cam', **kwargs)
        setup_sim_time(self)  # before any timer: how /clock is read (hexa_ros.sim_time)
        p = declare_all(self, PARAMS)
        task = load_task(
            p['task'], feed_m_min=p['feed_m_min'] or None, interpreter=p['interpreter'], ini=p['ini'] or None
        )
        machine = load_machine(p['machine'])
        plan = planned(
            task, load_machine(p['plan_machine']) if p['plan_machine'] else machine, p['feed_plan'] == 'auto'
        )
        if plan is not None:
            task = plan.task
            self.get_logger().debug(f'{task.name}: feed plan {plan.summary()}')
        check_task(task, machine)
        # The same calls as hexa_eval.runner.prepare (the CAD precision is an error source).
        table = setpoint_table(
            task, machine, p['T_p_s'], derivatives=p['derivatives'], cad_resolution_mm=p['cad_resolution_mm']
        )
        T_c = p['T_c_s'] or task.T_c_s or p['T_p_s']
        chord = p['chord_mm'] if p['chord_mm'] >= 0 else task.chord_mm
        path = theoretical_path(task, T_c, chord)
        self._pubs = [
            self.create_publisher(String, topics.TASK, qos.TABLE),
            self.create_publisher(Path, topics.NOMINAL_PATH, qos.TABLE),
            self.create_publisher(type(_table_msg(table)), topics.SETPOINTS, qos.TABLE),
        ]
        self._pubs[0].publish(String(data=json.dumps(task.to_document())))
        self._pubs[1].publish(_path_msg(path, p['frame_prefix'] + conversions.BASE_FRAME))
        self._pubs[2].publish(_table_msg(table))
        self.get_logger().debug(f'{task.name}: {table.t_s.shape[0]} set-points, {path.n_points} path points')


def _table_msg(table):
    """The table as a JointTrajectory: the rates it does not send (derivatives: positions_only) are
    empty fields, so the receiver picks its spline from what is there (SetpointTable.sent)."""
    times_ns = [seconds_to_ns(t) for t in table.t_s]
    return conversions.trajectory(0, conversions.LEG_NAMES, times_ns, *table.sent())


def _path_msg(path, frame_id: str = conversions.BASE_FRAME) -> Path:
    """The theoretical path as hexa_plant.seeds.PathSeeds.from_path reads it: integer-ns stamps
    from 0, float64 positions, quaternions_from_matrices(R); the plant seeds Newton from it."""
    msg = Path()
    msg.header.frame_id = frame_id
    stamps = seconds_to_ns(path.t_s)
    q = quaternions_from_matrices(path.R)
    msg.poses = [
        conversions.pose_stamped(int(stamps[j]), path.position_mm[j], q[j], frame_id) for j in range(stamps.shape[0])
    ]
    return msg


def main(argv=None) -> int:
    return node_main(Cam, argv)


if __name__ == '__main__':
    raise SystemExit(main())
