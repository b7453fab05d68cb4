"""The six legs of a URDF: each a chain of joints from the root link to a foot link.

A leg is the path from the root (the body) to a foot: any fixed joints, exactly three
revolute joints that move on their own (coxa, femur, tibia, in that order from the body),
and any mimic joints (which follow one of those three). Without a map of the feet the feet are the
leaf links below three moving joints; a leaf on a shorter branch of a leg (a sensor on the
femur) is not a foot. Each refusal names the joint, or the link, and its line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import option
from planner.urdf.urdf_source import UrdfJoint, UrdfModel

__all__ = ["LegChain", "leg_chains", "path_to"]

#: Joints a leg's coxa, femur and tibia may be, and the other kinds a leg may hold.
MOVING = "revolute"


@dataclass(frozen=True)
class LegChain:
    """One leg of a URDF.

    Attributes:
        foot: the foot's link.
        path: every joint from the root to the foot, in order.
        moving: its coxa, femur and tibia joints (revolute, not mimic), in order.
        tip_m: (3,) the foot in its link's frame [m]: the link's origin, or, for a tibia
            link with no foot link below it, the end of its geometry.
        tip_from: where the foot is, in words (for the robot file's comment).
    """

    foot: str
    path: tuple[UrdfJoint, ...]
    moving: tuple[UrdfJoint, UrdfJoint, UrdfJoint]
    tip_m: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    tip_from: str = "the link's origin"


def path_to(model: UrdfModel, link: str) -> tuple[UrdfJoint, ...]:
    """The joints from the root link down to ``link``."""
    out: list[UrdfJoint] = []
    joint = model.above(link)
    while joint is not None:
        out.append(joint)
        joint = model.above(joint.parent)
    return tuple(reversed(out))


def _moving(model: UrdfModel, path: tuple[UrdfJoint, ...]) -> tuple[UrdfJoint, ...]:
    """The joints of ``path`` that move on their own (refusing kinds a leg cannot have)."""
    out = []
    for j in path:
        if j.kind in ("floating", "planar"):
            raise model.error(j.line, f"joint {j.name}", j.kind,
                              "revolute or fixed joints in a leg", problem=f"a {j.kind} joint")
        if j.kind == "fixed" or j.mimic is not None:
            continue
        if j.kind == "prismatic":
            raise model.error(j.line, f"joint {j.name}", j.kind,
                              "a revolute joint (hexaplan's legs turn at the coxa, femur "
                              "and tibia)", problem="a prismatic joint")
        if j.kind == "continuous":
            raise model.error(j.line, f"joint {j.name}", j.kind,
                              "a revolute joint with its limits (hexaplan plans within "
                              "them)", problem="a continuous joint, without limits")
        out.append(j)
    return tuple(out)


def _chain(model: UrdfModel, foot: str, named: bool = False) -> LegChain:
    path = path_to(model, foot)
    moving = _moving(model, path)
    for j in path:
        if j.mimic is not None and j.mimic[0] not in {m.name for m in moving}:
            raise model.error(j.line, f"joint {j.name}.mimic", j.mimic[0],
                              "a joint of its own leg to follow")
    if len(moving) != 3:
        at = moving[3] if len(moving) > 3 else (moving[-1] if moving else path[-1])
        raise model.error(at.line, f"joint {at.name}", [m.name for m in moving],
                          "3 (coxa, femur, tibia)",
                          problem=f"the leg to link {foot} has {len(moving)} moving joints "
                                  f"({', '.join(m.name for m in moving)})")
    for j in moving:
        if j.lower is None or j.upper is None:
            raise model.error(j.line, f"joint {j.name}.limit", None,
                              "lower and upper limits (radians)", problem="no limits")
        if not j.lower < j.upper:
            raise model.error(j.line, f"joint {j.name}.limit", [j.lower, j.upper],
                              "a lower limit below the upper one (radians)")
    chain = LegChain(foot, path, (moving[0], moving[1], moving[2]))
    ends = model.ends_m.get(foot)
    if not named and path[-1] is moving[2] and ends is not None:
        # the tibia link is the leaf: the foot is where its geometry ends, farthest out
        far = ends[int(np.argmax(np.linalg.norm(ends, axis=1)))]
        chain = LegChain(foot, path, chain.moving, np.array(far, dtype=float),
                         "the end of the link's geometry (no foot link below it)")
    return chain


def leg_chains(model: UrdfModel, feet: Mapping[str, str] | None = None) -> dict[str, LegChain]:
    """The URDF's legs: foot link -> chain (``feet``: leg name -> foot link, when given).

    Raises:
        UrdfError: a foot that is no link, a leg whose moving joints are not three revolute
            joints with limits, two feet below one tibia, or another number of legs than 6.
    """
    if feet is not None:
        for leg, link in feet.items():
            if link not in model.links:
                raise model.error(None, f"{option('feet')} {leg}", link,
                                  "the name of a link of the file", problem=f"no link {link!r}")
        chains = {link: _chain(model, link, named=True) for link in feet.values()}
        return _distinct(model, chains)
    chains = {leaf: _chain(model, leaf) for leaf in _feet(model)}
    if len(chains) != 6:
        raise model.error(None, "", sorted(chains), "6 legs (a hexapod), or the feet named "
                          f"with {option('feet')}", problem=f"{len(chains)} legs found (feet: "
                          f"{', '.join(sorted(chains)[:8]) or 'none'})")
    return _distinct(model, chains)


def _feet(model: UrdfModel) -> list[str]:
    """The leaf links below moving joints, but those on a shorter branch of a leg."""
    leaves = [name for name in model.links if not model.below(name)]
    found: dict[str, tuple[UrdfJoint, ...]] = {}
    for leaf in leaves:
        moving = _moving(model, path_to(model, leaf))
        if moving:
            found[leaf] = moving
    names = {leaf: tuple(j.name for j in m) for leaf, m in found.items()}
    # a leaf on a shorter branch of a longer leg (its joints a prefix of another's) is no foot
    feet_found = [leaf for leaf, n in names.items()
                  if not any(len(o) > len(n) and o[:len(n)] == n for o in names.values())]
    by_joints: dict[tuple[str, ...], list[str]] = {}
    for leaf in feet_found:
        by_joints.setdefault(names[leaf], []).append(leaf)
    for joints, leafs in by_joints.items():
        if len(joints) != 3:
            _chain(model, leafs[0])       # refuses the leg for its count of joints
        if len(leafs) > 1:
            last = model.joints[joints[-1]]
            raise model.error(last.line, f"joint {last.name}", leafs,
                              f"one foot link below it (name the feet with {option('feet')} "
                              "LF=link,LM=link,...)",
                              problem=f"{len(leafs)} leaf links below it "
                                      f"({', '.join(leafs[:4])})")
    return feet_found


def _distinct(model: UrdfModel, chains: dict[str, LegChain]) -> dict[str, LegChain]:
    owner: dict[str, str] = {}
    for foot, chain in chains.items():
        for j in chain.moving:
            if j.name in owner:
                raise model.error(j.line, f"joint {j.name}", j.name, "each joint in one leg",
                                  problem=f"in the legs to {owner[j.name]} and {foot}")
            owner[j.name] = foot
    return chains
