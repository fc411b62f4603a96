"""The exception and warning types of kinchain's URDF/xacro readers (re-exported by ``kinchain.io.urdf``)."""

from __future__ import annotations

import warnings

__all__ = ["URDFError", "URDFNotSupportedError", "URDFWarning", "missing_meshes_text", "strip_source", "warn_once",
           "with_context"]


class URDFError(ValueError):
    """A URDF file kinchain cannot read: the message names the file and the element."""

    __module__ = "kinchain.io.urdf"   # the public path (tracebacks, pickling)


class URDFNotSupportedError(URDFError, NotImplementedError):
    """A valid URDF feature kinchain's serial chains do not model (floating/planar joints, unexpanded xacro)."""

    __module__ = "kinchain.io.urdf"


class URDFWarning(UserWarning):
    """Something in a URDF file outside the chosen chain was ignored, or a mesh file was not found.

    At most one per load; the message names the file and the elements. The parts are also
    attributes, for front ends that word them their own way (the command line names its
    ``--package-dir`` option, and mentions meshes only where it uses them): ``source`` (the file
    name), ``notes`` (what was ignored or changed, one text each), ``collision_note`` (the file has
    no ``<collision>`` elements: its visuals serve as collision geometry; "" otherwise) and
    ``missing_meshes`` (the mesh URIs that were not found).
    """

    __module__ = "kinchain.io.urdf"
    source: str = ""
    notes: tuple = ()
    missing_meshes: tuple = ()
    collision_note: str = ""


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


def missing_meshes_text(missing) -> str:
    """"3 mesh file(s) not found (a.stl, b.stl, c.stl)", each file once, at most three named."""
    missing = list(dict.fromkeys(missing))
    shown = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
    return f"{len(missing)} mesh file(s) not found ({shown})"


def warn_once(notes, xacro, missing, src, stacklevel):
    parts = list(notes.values())
    if xacro:
        parts.append(f"ignored leftover xacro: {', '.join(dict.fromkeys(xacro))}")
    # the notes about the file, and the one about its geometry (what only collision checks care about)
    file_notes = tuple(v for k, v in notes.items() if k != "<collision>") + tuple(parts[len(notes):])
    if missing:
        parts.append(missing_meshes_text(missing) + "; robot.visuals and robot.collisions keep the URIs "
                     "(pass `package_dirs`)")
    if parts:
        w = URDFWarning(f"{src}: " + "; ".join(parts) + ".")
        w.source, w.notes, w.missing_meshes = src, file_notes, tuple(missing)
        w.collision_note = notes.get("<collision>", "")
        warnings.warn(w, stacklevel=stacklevel)


def strip_source(msg, src):
    """`msg` without its leading "file: " and final full stop (to list it inside another message)."""
    msg = msg[len(src) + 2:] if msg.startswith(f"{src}: ") else msg
    return msg.rstrip(".")
