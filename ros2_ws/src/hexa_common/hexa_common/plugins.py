"""Plug-ins named by text: a built-in name, or ``module.path:ClassName`` (what ros2_control's
pluginlib and Python's entry points both spell with a colon).

One loader for every plug-in kind (servo laws, set-point sources, FKP solvers): each kind keeps
its table of built-in names, which map to ``module:attribute`` texts too, so a built-in is
imported only when it is used (the CLI stays fast) and a user's class goes the same way as ours.
"""

from __future__ import annotations

import importlib
import re

from hexa_common.exceptions import PluginError

__all__ = ['PluginError', 'load_plugin']

#: module.path:Attribute, each part a Python identifier.
_SPEC = re.compile(r'^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*$')


def load_plugin(kind: str, name, builtins: dict[str, str]):
    """The object ``name`` names: ``builtins[name]`` if it is a built-in, else ``module:attr``.

    ``kind`` names the plug-in kind in the error ('servo law'); ``builtins`` maps each built-in
    name to its ``module:attr`` text."""
    if not isinstance(name, str) or not name:
        raise PluginError(f'{kind}: expected a name, got {name!r}')
    spec = builtins.get(name, name)
    if not _SPEC.match(spec):
        known = ', '.join(sorted(builtins))
        raise PluginError(f"{kind}: {name!r} is neither a built-in ({known}) nor 'module.path:ClassName'")
    module_name, _, attr = spec.partition(':')
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise PluginError(f'{kind}: {name!r}: cannot import {module_name!r}: {exc}') from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise PluginError(f'{kind}: {name!r}: module {module_name!r} has no {attr!r}') from None
