"""path_follower: the paper's joint interpolator (hexa_cnc.follower.PathFollower) on the SDK's
follower node: one block of N = floor(T_p/T_s) points per axis every T_p, one T_p ahead, on
/hexa/axis_<i>/setpoint (the contract: hexa_ros.sdk.FollowerNode)."""

from __future__ import annotations

from hexa_cnc.follower import PathFollower
from hexa_common.limits import SIM_LIMITS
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
        'order 21 fixed acceleration [mm/s^2] (0: calculated)',
        unset=0.0,
    ),
    ParamSpec.of(
        'setpoint_resolution_mm', ERROR_LIMITS['setpoint_resolution_mm'], 1e-4, 'set-point digitization [mm] (0: off)'
    ),
]


class Follower(FollowerNode):
    PARAMS = PARAMS

    def make_source(self, table: Table) -> PathFollower:
        p = self.params
        return PathFollower(
            table.t_s,
            table.position_mm,
            table.velocity_mm_s,
            table.accel_mm_s2,
            p['order'],
            p['T_p_s'],
            p['T_s_s'],
            accel_max_mm_s2=p['accel_max_mm_s2'] or None,
            resolution_mm=p['setpoint_resolution_mm'] or None,
        )


def main(argv=None) -> int:
    return run(Follower, argv)


if __name__ == '__main__':
    raise SystemExit(main())
