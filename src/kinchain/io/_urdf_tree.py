"""The parsed URDF tree (`Tree`) and the default tip, shared by the URDF reader and its visuals."""

from __future__ import annotations

from dataclasses import dataclass

from ._errors import URDFError

__all__ = ["Tree", "default_tip"]

_MOVING = ("revolute", "continuous", "prismatic")


@dataclass
class Tree:
    """What the file says, with every problem kept aside until the chosen chain needs it."""
    links: dict                 # name -> first <link> element
    joints: dict                # name -> _Joint (joints that have a place in the tree)
    up: dict                    # child link -> _Joint (its parent joint)
    link_problems: dict         # link -> why the joint above it is unusable
    notes: dict                 # element ("joint 'x'", ...) -> what was ignored or changed
    xacro: list                 # leftover xacro elements / expressions (for messages)
    twice_links: set            # link names defined more than once (a chain may not use them)



def default_tip(base, children, src):
    """The only leaf below `base` reached through a moving joint (else the only leaf)."""
    leaves, moved, todo = [], [], [(base, False)]
    while todo:
        lk, through = todo.pop()
        kids = children.get(lk, ())
        if not kids:
            leaves.append(lk)
            if through:
                moved.append(lk)
        todo.extend((j.child, through or j.type in _MOVING) for j in reversed(kids))
    if len(moved) == 1:
        return moved[0]
    if len(leaves) == 1:
        return leaves[0]
    many = moved or leaves
    raise URDFError(f"{src}: link {base!r} has {len(many)} leaf links below it ({', '.join(many)})"
                    + (" reached through a moving joint" if moved else "") + "; pass `tip` to choose one.")
