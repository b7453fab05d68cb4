"""A URDF file read for ``hexaplan import-urdf``: its links and joints, each with its line.

The one module that touches the parser (``yourdfpy``, ``pip install 'hexaplan[urdf]'``):
the file is read bounded, parsed strictly by lxml (which ``yourdfpy`` is built on) for the
lines of its elements and the attributes hexaplan reads, then by ``yourdfpy`` into joint
origins, axes, limits and mimic rules. Lengths stay in metres and angles in radians here,
as the URDF writes them.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gaits.infra.errors import HexaplanError, InputError, SourceLocation
from gaits.infra.input_files import read_bytes_bounded

__all__ = ["UrdfError", "UrdfJoint", "UrdfModel", "read_urdf", "MAX_URDF_BYTES",
           "MAX_URDF_ELEMENTS"]

#: Largest URDF read [bytes] and most links plus joints it may have.
MAX_URDF_BYTES = 8 << 20
MAX_URDF_ELEMENTS = 10_000
#: Joint types a URDF may name.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


class UrdfError(InputError):
    """A URDF hexaplan cannot read, or whose legs it cannot express (one line, its line)."""


Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF.

    Attributes:
        name, kind: its name and type (``revolute``, ``fixed``...).
        parent, child: its links.
        origin: (4, 4) its frame in the parent link's [m], read-only.
        axis: (3,) unit axis in its own frame.
        lower, upper: limits [rad] (None: not given).
        velocity, effort: limits [rad/s, N·m] (None or 0: not given).
        mimic: (joint it follows, multiplier, offset [rad]) or None.
        line: its line in the file.
    """

    name: str
    kind: str
    parent: str
    child: str
    origin: Array
    axis: Array
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    mimic: tuple[str, float, float] | None
    line: int


@dataclass(frozen=True)
class UrdfModel:
    """A URDF's tree: joints by name, each link's line, mass and the joint above it.

    Attributes:
        path: the file.
        name: the ``<robot name>``.
        root: the link no joint has as its child (the body).
        joints: name -> joint, in file order.
        links: link name -> its line.
        masses_kg: link name -> its ``<inertial><mass>`` (links without one left out).
        coms_m: link name -> (3,) its ``<inertial><origin>`` [m] (where a mass is given).
        ends_m: link name -> (k, 3) where its geometry may end, in its frame [m]: each
            sphere's centre, each cylinder's two end centres, each box's six face centres
            (collision geometry, else visual; meshes give none; links without any left out).
    """

    path: Path
    name: str
    root: str
    joints: dict[str, UrdfJoint]
    links: dict[str, int]
    masses_kg: dict[str, float]
    coms_m: dict[str, Array]
    ends_m: dict[str, Array] = field(default_factory=dict)

    def at(self, line: int | None) -> SourceLocation:
        """The file at ``line``."""
        return SourceLocation(self.path, line)

    def error(self, line: int | None, key: str, value: Any, expected: str,
              problem: str | None = None) -> UrdfError:
        """A :class:`UrdfError` at ``line``, about ``key`` (``joint lf_coxa.axis``)."""
        return UrdfError(self.at(line), key, value, expected, problem=problem)

    def above(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (None for the root)."""
        return self._above.get(link)

    def below(self, link: str) -> tuple[UrdfJoint, ...]:
        """The joints whose parent is ``link``, in file order."""
        return self._below.get(link, ())

    @cached_property
    def _above(self) -> dict[str, UrdfJoint]:
        return {j.child: j for j in self.joints.values()}

    @cached_property
    def _below(self) -> dict[str, tuple[UrdfJoint, ...]]:
        out: dict[str, list[UrdfJoint]] = {}
        for j in self.joints.values():
            out.setdefault(j.parent, []).append(j)
        return {k: tuple(v) for k, v in out.items()}


def _etree() -> Any:
    try:
        import yourdfpy  # noqa: F401 - checked here: the parse needs both
        from lxml import etree
    except ImportError as err:
        raise HexaplanError("import-urdf needs yourdfpy: pip install 'hexaplan[urdf]'") \
            from err
    return etree


def _floats(model: UrdfModel, element: Any, attr: str, count: int, key: str) -> None:
    text = element.get(attr)
    if text is None:
        return
    parts = text.split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise model.error(element.sourceline, f"{key}.{attr}", text,
                          f"{count} finite number{'s' if count > 1 else ''}")


def _parse_strict(path: Path, raw: bytes) -> Any:
    etree = _etree()
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=False, remove_comments=True)
    try:
        root = etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as err:
        line, col = (err.position if err.position else (err.lineno, None))
        raise UrdfError(SourceLocation(path, line, col), "", None, "well-formed XML",
                        problem=f"not XML ({err.msg})") from None
    for el in root.iter():      # xacro's output keeps its namespace: its elements are refused
        if not isinstance(el.tag, str):
            continue
        macro = "xacro" in el.tag or any("${" in str(v) for v in el.attrib.values())
        if macro:
            raise UrdfError(SourceLocation(path, el.sourceline), "", el.tag.split("}")[-1],
                            "a URDF, its xacro macros expanded (run xacro on it first)")
    info = root.getroottree().docinfo
    if info.doctype or info.internalDTD is not None:
        raise UrdfError(SourceLocation(path, 1), "", info.doctype or "<!DOCTYPE ...>",
                        "a URDF without a DOCTYPE (hexaplan reads no entities)")
    if root.tag != "robot":
        raise UrdfError(SourceLocation(path, root.sourceline), "", root.tag,
                        "a URDF: a <robot> element at the top")
    return root


def _check_elements(path: Path, root: Any) -> tuple[dict[str, int], dict[str, int]]:
    """Every link and joint named once, every number hexaplan reads a number (with lines)."""
    shell = UrdfModel(path, "", "", {}, {}, {}, {})
    links: dict[str, int] = {}
    joints: dict[str, int] = {}
    elements = root.findall("link") + root.findall("joint")
    if len(elements) > MAX_URDF_ELEMENTS:
        raise shell.error(None, "", len(elements),
                          f"at most {MAX_URDF_ELEMENTS} links and joints")
    for tag, seen in (("link", links), ("joint", joints)):
        for el in root.findall(tag):
            name = el.get("name")
            if not name:
                raise shell.error(el.sourceline, tag, None, f"a <{tag}> with a name")
            if name in seen:
                raise shell.error(el.sourceline, f"{tag} {name}", name,
                                  f"each {tag} named once (also at line {seen[name]})")
            seen[name] = el.sourceline
    for el in root.findall("joint"):
        _check_joint(shell, el, links)
    for el in root.findall("link"):
        for node in el.findall("inertial/mass"):
            _floats(shell, node, "value", 1, f"link {el.get('name')}.inertial.mass")
        for node in el.findall("inertial/origin"):
            _floats(shell, node, "xyz", 3, f"link {el.get('name')}.inertial.origin")
    return links, joints


def _check_joint(shell: UrdfModel, el: Any, links: dict[str, int]) -> None:
    """One ``<joint>``: a known type, existing links, numbers where hexaplan reads them."""
    key = f"joint {el.get('name')}"
    kind = el.get("type")
    if kind not in JOINT_TYPES:
        raise shell.error(el.sourceline, f"{key}.type", kind, ", ".join(JOINT_TYPES))
    for sub in ("parent", "child"):
        node = el.find(sub)
        link = node.get("link") if node is not None else None
        if link not in links:
            raise shell.error(el.sourceline if node is None else node.sourceline,
                              f"{key}.{sub}", link, "the name of a link of the file",
                              problem=f"no link {link!r}" if link else f"no <{sub}>")
    for node in el.findall("origin"):
        _floats(shell, node, "xyz", 3, f"{key}.origin")
        _floats(shell, node, "rpy", 3, f"{key}.origin")
    for node in el.findall("axis"):
        _floats(shell, node, "xyz", 3, f"{key}.axis")
        if node.get("xyz") is not None and not any(float(v) for v in node.get("xyz").split()):
            raise shell.error(node.sourceline, f"{key}.axis.xyz", node.get("xyz"),
                              "an axis that is not zero")
    for node in el.findall("limit"):
        for attr in ("lower", "upper", "velocity", "effort"):
            _floats(shell, node, attr, 1, f"{key}.limit")
    for node in el.findall("mimic"):
        _floats(shell, node, "multiplier", 1, f"{key}.mimic")
        _floats(shell, node, "offset", 1, f"{key}.mimic")


def read_urdf(path: str | Path) -> UrdfModel:
    """Read a URDF: its tree, every joint's frame and limits, each element's line.

    Raises:
        UrdfError: not a readable, well-formed URDF; a link or joint named twice; a joint
            whose parent or child is no link; a number that is not one; a link that is the
            child of two joints; no single root.
        HexaplanError: ``yourdfpy`` is not installed.
    """
    path = Path(path)
    raw = read_bytes_bounded(path, "a readable URDF file", MAX_URDF_BYTES, UrdfError)
    root = _parse_strict(path, raw)
    links, joint_lines = _check_elements(path, root)
    import yourdfpy

    try:
        parsed = yourdfpy.URDF.load(io.BytesIO(raw), build_scene_graph=False,
                                    load_meshes=False, build_collision_scene_graph=False)
    except Exception as err:  # the parser's own refusal, whatever its type
        raise UrdfError(SourceLocation(path), "", None, "a URDF yourdfpy can read",
                        problem=f"the parser refused it ({type(err).__name__}: {err})") from None
    joints: dict[str, UrdfJoint] = {}
    for j in parsed.robot.joints:
        joints[j.name] = _joint(j, joint_lines[j.name])
    masses, coms = {}, {}
    for link in parsed.robot.links:
        if link.inertial is not None and link.inertial.mass is not None:
            masses[link.name] = float(link.inertial.mass)
            origin = link.inertial.origin
            coms[link.name] = np.array(origin[:3, 3] if origin is not None else np.zeros(3),
                                       dtype=float)
    ends = {link.name: e for link in parsed.robot.links
            if (e := _geometry_ends(link.collisions or link.visuals)) is not None}
    model = UrdfModel(path, str(parsed.robot.name or path.stem), "", joints, links,
                      masses, coms, ends)
    return _rooted(model)


def _geometry_ends(shapes: Any) -> Array | None:
    """(k, 3) the points where a link's shapes may end, in its frame [m] (None: none)."""
    points = []
    for shape in shapes or ():
        origin = np.eye(4) if shape.origin is None else np.asarray(shape.origin, dtype=float)
        g = shape.geometry
        local: list[list[float]] = []
        if g.sphere is not None:
            local = [[0.0, 0.0, 0.0]]
        elif g.cylinder is not None:
            half = float(g.cylinder.length) / 2
            local = [[0.0, 0.0, half], [0.0, 0.0, -half]]
        elif g.box is not None:
            hx, hy, hz = (float(v) / 2 for v in g.box.size)
            local = [[hx, 0, 0], [-hx, 0, 0], [0, hy, 0], [0, -hy, 0], [0, 0, hz], [0, 0, -hz]]
        for p in local:
            points.append(origin[:3, :3] @ np.array(p, dtype=float) + origin[:3, 3])
    if not points:
        return None
    out = np.array(points)
    out.setflags(write=False)
    return out


def _joint(j: Any, line: int) -> UrdfJoint:
    origin = np.array(np.eye(4) if j.origin is None else j.origin, dtype=float)
    origin.setflags(write=False)
    axis = np.array([1.0, 0.0, 0.0] if j.axis is None else j.axis, dtype=float)
    limit, mimic = j.limit, j.mimic
    return UrdfJoint(
        name=j.name, kind=j.type, parent=j.parent, child=j.child, origin=origin, axis=axis,
        lower=None if limit is None or limit.lower is None else float(limit.lower),
        upper=None if limit is None or limit.upper is None else float(limit.upper),
        velocity=None if limit is None or limit.velocity is None else float(limit.velocity),
        effort=None if limit is None or limit.effort is None else float(limit.effort),
        mimic=None if mimic is None else (str(mimic.joint), float(mimic.multiplier or 1.0),
                                          float(mimic.offset or 0.0)),
        line=line)


def _rooted(model: UrdfModel) -> UrdfModel:
    """The model with its root: one link that is no joint's child, every link reached once."""
    above: dict[str, UrdfJoint] = {}
    for j in model.joints.values():
        if j.child in above:
            raise model.error(j.line, f"joint {j.name}.child", j.child,
                              f"a link that is one joint's child (also joint "
                              f"{above[j.child].name}'s): a URDF is a tree")
        above[j.child] = j
    roots = [name for name in model.links if name not in above]
    if len(roots) != 1:
        line = model.links[roots[1]] if len(roots) > 1 else None
        raise model.error(line, "", roots, "one root link (the body) that no joint moves",
                          problem=f"{len(roots)} root links ({', '.join(roots[:4])})")
    for name in model.links:        # a cycle leaves links that never reach the root
        seen, link = set(), name
        while link in above:
            if link in seen:
                raise model.error(model.links[name], f"link {name}", name,
                                  "a tree of links (this one is in a loop of joints)")
            seen.add(link)
            link = above[link].parent
    root, joints, links = roots[0], dict(model.joints), dict(model.links)
    below = [j for j in joints.values() if j.parent == root]
    if len(below) == 1 and below[0].kind == "floating":   # a world link: the body is below
        del joints[below[0].name], links[root]
        root = below[0].child
    return UrdfModel(model.path, model.name, root, joints, links, model.masses_kg,
                     model.coms_m, model.ends_m)
