"""The exception and warning types of kinchain's URDF/xacro readers (re-exported by ``kinchain.io.urdf``)."""

from __future__ import annotations

import warnings

__all__ = ["URDFError", "URDFNotSupportedError", "URDFWarning", "strip_source", "warn_once", "with_context"]


class URDFError(ValueError):
    """A URDF file kinchain cannot read: the message names the file and the element."""

    __module__ = "kinchain.io.urdf"   # the public path (tracebacks, pickling)


class URDFNotSupportedError(URDFError, NotImplementedError):
    """A valid URDF feature kinchain's serial chains do not model (floating/planar joints, unexpanded xacro)."""

    __module__ = "kinchain.io.urdf"


class URDFWarning(UserWarning):
    """Something in a URDF file outside the chosen chain was ignored, or a mesh file was not found.

    At most one per load; the message names the file and the elements.
    """

    __module__ = "kinchain.io.urdf"


def with_context(exc, notes, xacro):
    """The chain's error, with what was ignored elsewhere and a xacro hint when that explains it."""
    msg = str(exc)
    others = [v for k, v in notes.items() if k not in msg]
    if others and not isinstance(exc, URDFNotSupportedError):
        msg = msg.rstrip(".") + f" (ignored elsewhere in the file: {'; '.join(others[:4])}" + \
            (f"; and {len(others) - 4} more" if len(others) > 4 else "") + ")."
    if xacro and not isinstance(exc, URDFNotSupportedError):
        return URDFNotSupportedError(f"{msg} {xacro[0]} found; this looks like a xacro file: load it as "
                                     "a .xacro file (xacro extra) or run xacro first.")
    return type(exc)(msg)


def warn_once(notes, xacro, missing, src, stacklevel):
    parts = list(notes.values())
    if xacro:
        parts.append(f"ignored leftover xacro: {', '.join(dict.fromkeys(xacro))}")
    if missing:
        shown = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
        parts.append(f"{len(missing)} mesh file(s) not found ({shown}); robot.visuals and robot.collisions keep "
                     "the URIs (pass `package_dirs`)")
    if parts:
        warnings.warn(f"{src}: " + "; ".join(parts) + ".", URDFWarning, stacklevel=stacklevel)


def strip_source(msg, src):
    """`msg` without its leading "file: " and final full stop (to list it inside another message)."""
    msg = msg[len(src) + 2:] if msg.startswith(f"{src}: ") else msg
    return msg.rstrip(".")
