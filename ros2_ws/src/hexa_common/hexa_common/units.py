"""Units at the ROS boundary (REP 103): the core computes in millimetres (mm/s, mm/s^2), every
message carries metres (m/s, m/s^2). The conversion is this one place, pure (no rclpy):
hexa_ros.wire and hexa_ros.conversions encode with mm_to_m and decode with m_to_mm.

Each function is one correctly rounded IEEE operation per element (a division or a
multiplication by 1000), elementwise on scalars and arrays alike, so every process that
encodes or decodes a value gets the same bits.

mm -> m -> mm is not the identity for every float (about one value in a hundred comes back
one ulp off), so a value that crosses a process boundary in the graph arrives rounded.
through_wire_mm is that rounding: the in-process runner (hexa_eval.runner) applies it at each
seam where the graph sends a value over the wire, so `hexa sim` and the graph compute on
identical floats and give the same bits.
"""

from __future__ import annotations

MM_PER_M = 1000.0


def mm_to_m(x):
    """Millimetres (mm/s, mm/s^2) -> metres (m/s, m/s^2): the encoder's one division."""
    return x / MM_PER_M


def m_to_mm(y):
    """Metres (m/s, m/s^2) -> millimetres (mm/s, mm/s^2): the decoder's one multiplication."""
    return y * MM_PER_M


def through_wire_mm(x):
    """The value of x (mm) a receiver decodes after a sender encoded it: m_to_mm(mm_to_m(x))."""
    return m_to_mm(mm_to_m(x))
