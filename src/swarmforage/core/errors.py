"""The error types of bad input: a value names the field, the value and what is allowed; a plug-in names itself."""

from __future__ import annotations

from typing import Any

__all__ = ["ConfigError", "PluginError", "plugin_raised"]


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field, the value and what is allowed."""

    def __init__(self, field_name: str, value: Any, allowed: str):
        self.field_name = field_name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field_name} = {value!r}: {allowed}")


class PluginError(ConfigError):
    """A plug-in (a controller, a noise form, a detector) gave the engine something it cannot use, or raised.

    A :class:`ConfigError`, so the command prints it as one line and exits 2, as for any bad
    input; the message names the plug-in, the function, and — for a value found in a compiled
    run — the robot and the step (``controller 'x': decide returned 100000000 for robot 3 at step
    120 (t = 3 s): must be …``). ``plugin``, ``robot`` and ``step`` are kept as attributes.
    """

    def __init__(self, message: str, plugin: str = "", robot: int | None = None, step: int | None = None):
        self.field_name = plugin
        self.value = None
        self.allowed = message
        self.plugin = plugin
        self.robot = robot
        self.step = step
        ValueError.__init__(self, message)


def plugin_raised(plugin: str, call: str, exc: BaseException) -> PluginError:
    """The :class:`PluginError` for ``exc`` raised by the plug-in function ``call`` of ``plugin``.

    One line: the exception's type and first line of text, and the innermost frame of the
    plug-in's own code (its file and line), so that a user sees where without a traceback.
    """
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    where = ""
    for frame in reversed(frames):
        if "/swarmforage/" not in frame.filename.replace("\\", "/") or "/examples/" in frame.filename:
            where = f" at {frame.filename}:{frame.lineno}"
            break
    else:
        if frames:
            where = f" at {frames[-1].filename}:{frames[-1].lineno}"
    text = str(exc).strip().splitlines()
    detail = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    return PluginError(f"controller {plugin!r}: {call} raised {detail}{where}", plugin)
