"""The QoS of every hexa stream, written down once (docs/topics.md mirrors this table).

- tables (task, nominal path, set-point table, run status, summary): published once,
  reliable + transient_local so a node that starts late still receives them.
- control streams (per-T_p set-point blocks, per-T_s commands, measurements, tool pose,
  /clock in lock-step): reliable + transient_local + keep-last CONTROL_DEPTH. Reliable
  because the lock-step barrier waits for every stamped sample; transient_local so a
  sample published before a subscription has matched (start-up race) is still delivered;
  deep history so observers that fall behind (recorder, evaluator) lose nothing.
- observers (evaluator, recorder) read with reliable + transient_local + keep-all.
- /clock: rclpy's TimeSource subscribes best-effort depth 1 (compatible with a reliable
  writer). The barrier never relies on a /clock sample arriving: the clock owner
  republishes the current tick while it waits, and every node derives the tick from the
  stamps of its inputs.
- realtime mode: reliable, transient_local (a reader that matches late still gets the last
  samples), with a deadline of one period plus margin (the contract a reader may check; hexa
  itself counts missed cycles from the stamps). A reader keeps the last REALTIME_DEPTH
  samples (the latest matter); a writer keeps CONTROL_DEPTH, as in lock-step, because a
  reliable writer can only resend what it still holds: an observer descheduled for a while on
  an overloaded machine must get its samples again, not lose them (seen with 8).
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Enough history for an observer to fall several seconds of lock-step behind.
CONTROL_DEPTH = 4096
TABLE_DEPTH = 1
STATUS_DEPTH = 16
DIAGNOSTICS_DEPTH = 100
REALTIME_DEPTH = 8
# A realtime deadline tolerates this fraction of one period of lateness before counting a miss.
DEADLINE_MARGIN = 0.5

TABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=TABLE_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

STATUS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STATUS_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

CONTROL = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=CONTROL_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

CLOCK = CONTROL

#: What only observers read, per tick (the visualizer's markers, the evaluator's errors): CONTROL in
#: both modes, as it is in no barrier and keeps no deadline.
OBSERVED = CONTROL

OBSERVER = QoSProfile(
    history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

# transient local: a reader that matches the evaluator late (a short run ends within discovery
# under load) still gets the last statuses, the final verdict among them, while the evaluator lives
DIAGNOSTICS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=DIAGNOSTICS_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def realtime_control(period_s: float, *, writer: bool = False) -> QoSProfile:
    """Realtime stream: a deadline of one period (+margin) counts misses; a reader keeps the
    latest samples, a writer enough to resend (module docstring)."""
    deadline_ns = int(round(period_s * (1.0 + DEADLINE_MARGIN) * 1e9))
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=CONTROL_DEPTH if writer else REALTIME_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        deadline=Duration(nanoseconds=deadline_ns),
    )


def control(mode: str, period_s: float, *, writer: bool = False) -> QoSProfile:
    """QoS of a control stream in the given timing mode ('lockstep' or 'realtime'), for its
    publisher (writer=True) or a subscription."""
    if mode == 'lockstep':
        return CONTROL
    if mode == 'realtime':
        return realtime_control(period_s, writer=writer)
    raise ValueError(f'mode: {mode!r} is not one of lockstep, realtime')
