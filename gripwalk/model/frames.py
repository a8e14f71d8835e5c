"""A Pinocchio model's frames and joints, read the same way by every part of gripwalk:
a frame found by name where names are shared (ANYmal C's), a copy with unique frame
names for Pinocchio's ``buildReducedModel``, a joint's axis and kind."""

from __future__ import annotations

import numpy as np

from gripwalk.errors import ModelError
from gripwalk.lazy import lazy_module

pin = lazy_module("pinocchio")


def frame_id(model: pin.Model, name: str) -> int:
    """The id of the frame called ``name``: the one frame of that name, or, where a
    joint or another frame shares it (ANYmal C names links after their joints), the
    link's (BODY) frame; else the first of them.

    Raises:
        ModelError: no frame has that name.
    """
    ids = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not ids:
        raise ModelError(f"no frame {name!r} in the model {model.name!r}")
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or ids)[0]


def unique_frame_names(model: pin.Model) -> pin.Model:
    """``model`` itself when its frames' names are unique, else a copy whose frames
    sharing a name are renamed ``NAME@TYPE`` (``LF_HAA@body``; joint frames keep
    theirs), the same frames at the same indices: Pinocchio's ``buildReducedModel``
    looks frames up by name and refuses a name several frames share."""
    names = [frame.name for frame in model.frames]
    shared = {name for name in names if names.count(name) > 1}
    if not shared:
        return model
    out = pin.Model(model)
    taken = set(names)
    for i, frame in enumerate(model.frames):
        if frame.name not in shared or frame.type == pin.FrameType.JOINT:
            continue
        new = f"{frame.name}@{str(frame.type).rsplit('.', 1)[-1].lower()}"
        while new in taken:
            new += "'"
        taken.add(new)
        renamed = pin.Frame(frame)
        renamed.name = new
        out.frames[i] = renamed
    return out


def joint_axis(model: pin.Model, joint_id: int) -> tuple[float, float, float] | None:
    """A revolute joint's axis (its own frame); None for any other joint."""
    joint = model.joints[joint_id]
    name = joint.shortname()
    simple = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
    if name in simple:
        return tuple(float(a) for a in simple[name])
    if name == "JointModelRevoluteUnaligned":
        return tuple(float(a) for a in joint.extract().axis)
    return None


def joint_motion(model: pin.Model, joint_id: int) -> tuple[np.ndarray, bool] | None:
    """A joint's axis (its own frame) and whether it is revolute (else prismatic);
    None for any other joint (unbounded revolute, spherical, ...)."""
    axis = joint_axis(model, joint_id)
    if axis is not None:
        return np.array(axis), True
    joint = model.joints[joint_id]
    name = joint.shortname()
    simple = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}
    if name in simple:
        return np.array(simple[name], dtype=float), False
    if name == "JointModelPrismaticUnaligned":
        return np.array(joint.extract().axis, dtype=float), False
    return None
