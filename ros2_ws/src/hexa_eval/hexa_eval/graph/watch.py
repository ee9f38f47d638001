"""Watching a running graph from the launcher: the plant's status, its silence, the start-up budget.

Shared by one process per node and composed: the plant reports every 0.25 s (hexa_ros.monitor);
silence is judged only once it ticks, before that the start-up budget applies (a cold numba cache
compiles for ~13 s). Progress and Ctrl-C are handled here too.
"""

from __future__ import annotations

import time

from hexa_eval.exceptions import GraphError

STATUS_SILENCE_S = 10.0  # the plant reports every 0.25 s; once it ticks, silence this long means it is gone


# Time for every node to start and the plant to begin ticking, silence included: start-up is
# process start, the CAM's table and the plant's start-up work (a cold numba cache compiles for
# ~13 s, more on a loaded machine; plant_node), which the plant reports while it works.
STARTUP_S = 180.0


DRAIN_S = 60.0
WATCH_SLICE_S = 0.05  # the launcher checks processes and status this often


def watch_run(monitor_spin, monitor, procs, n_ticks: int, progress, stop_flag, recording: bool) -> None:
    """Spin the launcher's monitor until summary (+ closed bag), or raise GraphError naming the node.
    ``procs``: the launcher's processes (each checked for an exit), None when composed."""
    t0 = time.monotonic()
    last_tick = -1
    while True:
        monitor_spin()
        if stop_flag is not None and stop_flag.requested:
            raise KeyboardInterrupt
        if procs is not None:
            for name, code in procs.exited():
                raise GraphError(
                    f'{name}: exited with code {code} during the run'
                    + (f' ({procs.tail(name)})' if procs.tail(name) else '')
                )
        st = monitor.status
        if st is not None:
            tick = st.get('n_ticks') if st.get('state') == 'done' else st.get('tick', 0)
            if progress and tick != last_tick:
                progress(max(0, min(int(tick or 0), n_ticks)), n_ticks)
                last_tick = tick
            if st.get('state') == 'stalled':
                who = ', '.join(st.get('waiting_for') or []) or 'unknown'
                raise GraphError(
                    f'stalled at tick {st.get("tick")}: no progress for {st.get("idle_s")} s, waiting for {who}'
                )
            # silence is judged once the run has started; before, the start-up budget applies
            if st.get('state') not in ('waiting', 'done') and monitor.status_age_s() > STATUS_SILENCE_S:
                raise GraphError(f'plant: no status for {monitor.status_age_s():.1f} s (hung or gone)')
            if st.get('state') == 'waiting' and time.monotonic() - t0 > STARTUP_S:
                if monitor.status_age_s() > STATUS_SILENCE_S:
                    raise GraphError(
                        f'plant: not started within {STARTUP_S:.0f} s and no status for '
                        f'{monitor.status_age_s():.1f} s (hung or gone)'
                    )
                waiting = st.get('waiting_for') or []
                who = ', '.join(waiting) or 'unknown'
                # what the nodes it waits for last logged (a crash loop, a hang in start-up, or
                # nothing: a discovery problem)
                named = [n for n in waiting if procs is not None and n in procs.logs]
                logs = [f'{n}: {procs.tail(n) or "(no output)"}' for n in named]
                raise GraphError(
                    f'not started within {STARTUP_S:.0f} s: the plant is waiting for {who}'
                    + (f' ({"; ".join(logs)})' if logs else '')
                )
        elif time.monotonic() - t0 > STARTUP_S:
            raise GraphError(f'plant: no status within {STARTUP_S:.0f} s of the start')
        if monitor.summary is not None and 'error' in monitor.summary:
            raise GraphError(monitor.summary['error'])
        if monitor.summary is not None and (monitor.recorder is not None or not recording):
            return
        if st is not None and st.get('state') == 'done' and time.monotonic() - monitor.status_at > DRAIN_S:
            missing = 'evaluator summary' if monitor.summary is None else 'recorder closing the bag'
            raise GraphError(f'run done but no {missing} within {DRAIN_S:.0f} s')


def init_context(domain_id: int):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    return ctx
