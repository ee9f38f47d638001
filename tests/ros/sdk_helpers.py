"""Node classes on hexa_ros.sdk for tests/ros/test_sdk.py, started by the graph from a prefix the
test makes (an executable in lib/sdk_test and the classes in the hexa_nodes entry-point group)."""

from hexa_ros.sdk import AxisNode, run


class EchoServo(AxisNode):
    """The smallest servo: commands the set-point itself (what hexa's ideal servo does)."""

    def command(self, k, setpoint, measured):
        return setpoint.position_mm, setpoint.velocity_mm_s


class BrokenServo(AxisNode):
    """A servo that cannot build its law."""

    def setup(self):
        raise ValueError(f'no law for axis {self.axis}')


def echo_main(argv=None):
    return run(EchoServo, argv)


def broken_main(argv=None):
    return run(BrokenServo, argv)
