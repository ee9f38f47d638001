"""The child process of hexa_cam.linuxcnc_interpreter: LinuxCNC's interpreter on one program.

Run as ``python -I linuxcnc_child.py PROGRAM SETTINGS_JSON PROGRESS_FILE``; standard library only
(it starts in isolated mode, without hexa on its path, so that it starts fast). It loads LinuxCNC's
gcode module by file path, runs ``gcode.parse`` with a canon object that records every call, and
prints {'result', 'error', 'line', 'message', 'events'} as JSON; the sequence number of each line
the interpreter reaches is written over the previous one in PROGRESS_FILE, so that a crash can
name the last one (a file, not a pipe: a long program never blocks on a reader).
"""

from __future__ import annotations

import json
import os
import sys

# Modal numbers (G code x 10) whose moves hexa cannot time by F: G93 inverse time, G95 per revolution;
# G33 / G33.1 spindle-synchronised, G76 threading.
SPECIAL_FEED_MODES = (930, 950)
SPECIAL_MOTION_MODES = (330, 331, 760)


class _Canon:
    """The canon object gcode.parse calls (AXIS's GLCanon protocol): every call becomes an event;
    the line number of each is the interpreter's sequence number (next_line)."""

    def __init__(self, settings: dict, progress_fd: int | None = None):
        self.parameter_file = settings['parameter_file']
        self._mask = settings['axis_mask']
        self._units = settings['length_units']
        self._fd = progress_fd
        self.lineno = 0
        self._modes = (940, 10)
        self.events = []

    def _add(self, *event):
        self.events.append((self.lineno,) + event)

    # -- motion and the state it depends on
    def next_line(self, state):
        # The feed mode (G93/G94/G95 as 930/940/950) and motion mode (G33 as 330, ...): the gcode
        # module has no canon call for them, and the state it gives with a line is the one the
        # previous line left, i.e. the modes its moves ran in; recorded under that line.
        modes = (state.feed_mode, state.motion_mode)
        if modes != self._modes or modes[0] in SPECIAL_FEED_MODES or modes[1] in SPECIAL_MOTION_MODES:
            self._modes = modes
            self._add('modes', *modes)
        self.lineno = state.sequence_number
        if self._fd is not None:
            # the latest line over the previous one, in a file: never blocks, never grows
            os.pwrite(self._fd, b'%20d' % self.lineno, 0)

    def straight_traverse(self, *p):
        self._add('traverse', p)

    def straight_feed(self, *p):
        self._add('feed', p)

    def arc_feed(self, *p):
        self._add('arc', p)

    def straight_probe(self, *p):
        self._add('refuse', 'probing (G38) is not supported: hexa does not simulate contact')

    def rigid_tap(self, *p):
        self._add('refuse', 'rigid tapping (G33.1) is not supported: it needs a spindle-synchronised axis')

    def set_feed_rate(self, rate):
        self._add('feed_rate', rate)

    def set_plane(self, plane):
        self._add('plane', plane)

    def set_g5x_offset(self, index, *p):
        self._add('g5x', p)

    def set_g92_offset(self, *p):
        self._add('g92', p)

    def set_xy_rotation(self, theta):
        self._add('rotation', theta)

    def tool_offset(self, *p):
        self._add('tool_offset', p)

    # -- what does not move the tool
    def comment(self, text):
        pass

    def message(self, text):
        pass

    def dwell(self, seconds):
        pass

    def change_tool(self, tool):
        pass

    def set_spindle_rate(self, *a):
        pass

    def set_traverse_rate(self, *a):
        pass

    def select_plane(self, *a):
        pass

    def user_defined_function(self, *a):
        pass

    def check_abort(self):
        return False

    # -- what the interpreter asks of the machine
    def get_external_length_units(self):
        return self._units

    def get_external_angular_units(self):
        return 1.0

    def get_axis_mask(self):
        return self._mask

    def get_block_delete(self):
        return False  # the switch is off, as in hexa's front end: a /-line is executed

    def get_tool(self, pocket):
        return (-1,) + (0.0,) * 12 + (0,)

    def __getattr__(self, name):
        # A canon call this class does not know (a newer gcode module): it does not move the tool.
        if name.startswith('__'):
            raise AttributeError(name)
        return lambda *a: None


def _child(program: str, settings_json: str, progress_path: str) -> int:
    """Run gcode.parse on one program; print {'result', 'line', 'message', 'events'} as JSON."""
    import importlib.machinery
    import importlib.util

    settings = json.loads(settings_json)
    if settings.get('python_dir'):
        sys.path.append(settings['python_dir'])  # LinuxCNC's own modules, for the INI's Python remaps
    loader = importlib.machinery.ExtensionFileLoader('gcode', settings['module'])
    spec = importlib.util.spec_from_file_location('gcode', settings['module'], loader=loader)
    gcode = importlib.util.module_from_spec(spec)
    loader.exec_module(gcode)
    sys.modules['gcode'] = gcode  # the interpreter's embedded Python (remaps) imports it by name
    # The result goes to the real stdout; whatever the interpreter or a remap's Python prints there
    # goes to stderr instead (the parent reads stdout as one JSON document).
    result_fd = os.dup(1)
    os.dup2(2, 1)
    os.environ['INI_FILE_NAME'] = settings['ini']
    os.chdir(settings['cwd'])
    canon = _Canon(settings, os.open(progress_path, os.O_WRONLY | os.O_CREAT, 0o600))
    result, line = gcode.parse(program, canon, list(settings['initcodes']))
    message = gcode.strerror(result) if result > gcode.MIN_ERROR else ''
    # The line of an error: the gcode module delivers the interpreter's current sequence number
    # (next_line) once more when it stops; parse's own number is one past it after a read error.
    out = {'result': result, 'error': result > gcode.MIN_ERROR, 'line': canon.lineno, 'message': message}
    out['events'] = canon.events
    sys.stdout.flush()
    with os.fdopen(result_fd, 'w') as result_file:
        result_file.write(json.dumps(out))
    return 0


if __name__ == '__main__':
    sys.exit(_child(sys.argv[1], sys.argv[2], sys.argv[3]))
