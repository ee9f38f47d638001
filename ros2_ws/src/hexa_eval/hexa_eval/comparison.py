"""One task, several controllers: the table and figure of ``hexa compare`` (issue 14).

Each controller profile runs the same task on the same machine with the same errors and seed;
a row holds what decides between them: the surface finish (max - min of ε_z), the largest
deviation from the nominal path, the largest following error the servos saw, the task's cycle
time, and the controller's abort if it stopped the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hexa_eval.report import format_um, render_table

HEADERS = ('controller', 'finish ε_z (µm)', '‖δ‖ max (µm)', 'following max (µm)', 'cycle (s)', 'aborted')


@dataclass(frozen=True)
class ComparisonRow:
    controller: str
    finish_um: float  # NaN: no cutting tick before an abort
    dev_max_um: float
    following_max_um: float
    cycle_s: float  # simulated time of the run (to the abort, if one)
    abort: dict | None

    @classmethod
    def of(cls, name: str, result) -> 'ComparisonRow':
        s = result.summary
        return cls(
            name,
            math.nan if s is None else float(s.finish_um),
            math.nan if s is None else float(s.dev_max_um),
            float(max(result.following_error_max_um)),
            float(result.simulated_s),
            result.abort,
        )

    def cells(self) -> list[str]:
        a = self.abort
        reason = 'no' if a is None else f'{a["code"]}: {a["message"]} at {a["t_s"]:.4f} s'
        return [
            self.controller,
            format_um(self.finish_um),
            format_um(self.dev_max_um),
            format_um(self.following_max_um),
            f'{self.cycle_s:.3f}',
            reason,
        ]

    def to_dict(self) -> dict:
        def clean(x):
            return None if isinstance(x, float) and math.isnan(x) else x

        return {
            'controller': self.controller,
            'finish_um': clean(self.finish_um),
            'dev_max_um': clean(self.dev_max_um),
            'following_max_um': self.following_max_um,
            'cycle_s': self.cycle_s,
            'aborted': self.abort,
        }


def comparison_table(rows: list[ComparisonRow], title: str | None = None) -> str:
    return render_table(HEADERS, [r.cells() for r in rows], title=title)
