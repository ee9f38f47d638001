"""path_follower: the controller profile's set-point source on the SDK's follower node: one block
of N = floor(T_p/T_s) points per axis every T_p, one T_p ahead, on /hexa/axis_<i>/setpoint (the
contract: hexa_ros.sdk.FollowerNode). The paper's profile interpolates the CAM's table with the
run's order (hexa_cnc.follower.PathFollower); others name their own (hexa_cnc.controller)."""

from __future__ import annotations

from types import SimpleNamespace

from hexa_cnc.controller import load_profile, servo_law, setpoint_source
from hexa_common.limits import GAIN_LIMITS, SIM_LIMITS
from hexa_plant.errors import LIMITS as ERROR_LIMITS
from hexa_ros.params import ParamSpec
from hexa_ros.sdk import LOOKAHEAD_BLOCKS, FollowerNode, Table, run

__all__ = ['LOOKAHEAD_BLOCKS', 'PARAMS', 'Follower', 'main']

# The contract's parameters and the interpolator's. Ranges and checks are the core's limit rows
# (hexa_common.limits, hexa_plant.errors.LIMITS).
PARAMS = FollowerNode.PARAMS + [
    ParamSpec.of('order', SIM_LIMITS['order'], 3, 'interpolation order'),
    ParamSpec.of(
        'accel_max_mm_s2',
        SIM_LIMITS['accel_max_mm_s2'],
        None,
        'order 21 fixed acceleration [m/s^2] (0: calculated)',
        unset=0.0,
    ),
    ParamSpec.of(
        'setpoint_resolution_mm', ERROR_LIMITS['setpoint_resolution_mm'], 1e-4, 'set-point digitization [m] (0: off)'
    ),
    ParamSpec.of('controller', SIM_LIMITS['controller'], 'paper', 'controller profile (built-in or YAML file)'),
    # a Cartesian planner (setpoints: cartesian_planner) plans the task itself, on the believed machine
    ParamSpec.of('task', SIM_LIMITS['task'], 'paper-line', 'built-in task name or task/G-code file path'),
    ParamSpec.of('interpreter', SIM_LIMITS['interpreter'], 'hexa', 'G-code front end: hexa or linuxcnc'),
    ParamSpec.of('ini', SIM_LIMITS['ini'], None, "LinuxCNC INI of interpreter linuxcnc ('': none)", unset=''),
    ParamSpec.of('machine', SIM_LIMITS['machine'], 'paper', 'the machine the CNC believes (built-in or YAML)'),
    ParamSpec.of(
        'feed_m_min', SIM_LIMITS['feed_m_min'], None, "feedrate override [m/s] (0: the task's own)", unset=0.0
    ),
    # the servo law's: accelerations go into the blocks when the law uses them (FF2)
    ParamSpec.of('servo', SIM_LIMITS['servo'], 'ideal', 'servo law of the paper profile'),
    ParamSpec.of('kp_1_s', GAIN_LIMITS['kp_1_s'], 300.0, 'PID proportional gain [1/s]'),
    ParamSpec.of('ki_1_s2', GAIN_LIMITS['ki_1_s2'], 0.0, 'PID integral gain [1/s^2]'),
    ParamSpec.of('kd', GAIN_LIMITS['kd'], 0.0, 'PID derivative gain [-]'),
    ParamSpec.of('kff', GAIN_LIMITS['kff'], 1.0, 'velocity feed-forward gain [-]'),
]


class Follower(FollowerNode):
    PARAMS = PARAMS

    def setup(self) -> None:
        p = self.params
        gains = {k: p[k] for k in ('kp_1_s', 'ki_1_s2', 'kd', 'kff')}
        self.profile = load_profile(p['controller'])
        law = servo_law(self.profile, n_axes=1, T_s_s=p['T_s_s'], servo=p['servo'], gains=gains)
        self.SEND_ACCELERATIONS = law.uses_acceleration

    def make_source(self, table: Table):
        p = self.params
        if self.profile.setpoints == 'cartesian_planner':  # LinuxCNC's way: the CNC plans the task itself
            from hexa_cam.task import load_task
            from hexa_plant.config import load_machine

            return setpoint_source(
                self.profile,
                task=load_task(
                    p['task'], feed_m_min=p['feed_m_min'] or None, interpreter=p['interpreter'], ini=p['ini'] or None
                ),
                machine=load_machine(p['machine']),
                T_p_s=p['T_p_s'],
                T_s_s=p['T_s_s'],
            )

        def rate(values):  # a rate the CAM did not send comes as an empty array
            return None if values is None or values.size == 0 else values

        cam_table = SimpleNamespace(
            t_s=table.t_s,
            length_mm=table.position_mm,
            velocity_mm_s=rate(table.velocity_mm_s),
            accel_mm_s2=rate(table.accel_mm_s2),
        )
        return setpoint_source(
            p['controller'],
            table=cam_table,
            order=p['order'],
            T_p_s=p['T_p_s'],
            T_s_s=p['T_s_s'],
            accel_max_mm_s2=p['accel_max_mm_s2'] or None,
            resolution_mm=p['setpoint_resolution_mm'] or None,
        )


def main(argv=None) -> int:
    return run(Follower, argv)


if __name__ == '__main__':
    raise SystemExit(main())
