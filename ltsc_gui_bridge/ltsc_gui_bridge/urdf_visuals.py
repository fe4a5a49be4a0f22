"""A URDF made of primitives, for drawing: per-link visuals and the joint tree.

The browser scene nests one frame per link as in the URDF tree (``/robot/<root>/<child>/…``)
and draws each link's primitives (cylinder, sphere, box) in its frame; a joint angle then
changes one frame's rotation only (a test checks the tree against the controller's pinocchio
kinematics). Meshes are not supported: the iiwa models of ``ltsc_control.core.robot_model``
are built from primitives only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from ltsc_control.core.rotations import rotation_to_wxyz, rpy_to_rotation

FloatArray = npt.NDArray[np.float64]

DEFAULT_RGBA = (0.7, 0.7, 0.7, 1.0)


class UrdfVisualError(ValueError):
    """The URDF cannot be drawn (not XML, or geometry this viewer does not know)."""


@dataclass(frozen=True)
class LinkVisual:
    """One visual primitive of a link.

    kind: "cylinder" (size = (radius, length), axis along the local z), "sphere"
    (size = (radius,)) or "box" (size = (x, y, z)), all in m.
    position (3,) m and wxyz (4,) (w, x, y, z): the primitive's origin in the link frame.
    rgba: colour, 0..1.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float]
    wxyz: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


def _floats(text: str | None, count: int, where: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in (text or "").split())
    except ValueError:
        raise UrdfVisualError(f"{where}: expected {count} numbers, got {text!r}") from None
    if len(values) != count or not all(np.isfinite(values)):
        raise UrdfVisualError(f"{where}: expected {count} finite numbers, got {text!r}")
    return values


def _rgba(
    element: ET.Element | None, materials: dict[str, tuple[float, ...]]
) -> tuple[float, float, float, float]:
    if element is None:
        return DEFAULT_RGBA
    color = element.find("color")
    if color is not None:
        r, g, b, a = _floats(color.get("rgba"), 4, "material color")
        return (r, g, b, a)
    named = materials.get(element.get("name", ""))
    if named is not None:
        r, g, b, a = named
        return (r, g, b, a)
    return DEFAULT_RGBA


def parse_link_visuals(urdf_xml: str) -> list[LinkVisual]:
    """Every visual primitive of every link, in document order.

    Raises UrdfVisualError for text that is not a URDF or a visual with a mesh or an
    unknown geometry (naming the link).
    """
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise UrdfVisualError(f"robot description is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfVisualError(f"robot description: root element is <{root.tag}>, not <robot>")
    materials: dict[str, tuple[float, ...]] = {}
    for material in root.findall("material"):
        color = material.find("color")
        if color is not None:
            materials[material.get("name", "")] = _floats(
                color.get("rgba"), 4, f"material {material.get('name')!r}"
            )
    visuals = []
    for link in root.findall("link"):
        name = link.get("name", "")
        for visual in link.findall("visual"):
            origin = visual.find("origin")
            xyz = (
                _floats(origin.get("xyz", "0 0 0"), 3, f"link {name!r} visual origin xyz")
                if (origin is not None)
                else (0.0, 0.0, 0.0)
            )
            rpy = (
                _floats(origin.get("rpy", "0 0 0"), 3, f"link {name!r} visual origin rpy")
                if (origin is not None)
                else (0.0, 0.0, 0.0)
            )
            geometry = visual.find("geometry")
            shape = geometry[0] if geometry is not None and len(geometry) else None
            if shape is None:
                raise UrdfVisualError(f"link {name!r}: a visual without geometry")
            size: tuple[float, ...]
            if shape.tag == "cylinder":
                size = (
                    _floats(shape.get("radius"), 1, f"link {name!r} cylinder radius")[0],
                    _floats(shape.get("length"), 1, f"link {name!r} cylinder length")[0],
                )
            elif shape.tag == "sphere":
                size = _floats(shape.get("radius"), 1, f"link {name!r} sphere radius")
            elif shape.tag == "box":
                size = _floats(shape.get("size"), 3, f"link {name!r} box size")
            else:
                raise UrdfVisualError(
                    f"link {name!r}: visual geometry <{shape.tag}> is not supported "
                    "(cylinder, sphere and box are)"
                )
            w, x, y, z = rotation_to_wxyz(rpy_to_rotation(rpy))
            visuals.append(
                LinkVisual(
                    link=name,
                    kind=shape.tag,
                    size=size,
                    position=(xyz[0], xyz[1], xyz[2]),
                    wxyz=(float(w), float(x), float(y), float(z)),
                    rgba=_rgba(visual.find("material"), materials),
                )
            )
    return visuals


@dataclass(frozen=True)
class UrdfJoint:
    """A joint of the URDF tree: the child link's frame in the parent link's frame.

    kind: "revolute", "continuous" or "fixed" (prismatic joints are not drawn here).
    position (3,) m and rotation (3, 3): the joint origin; axis (3,): unit rotation axis in
    the joint frame. At angle q the child frame is origin · Rot(axis, q).
    """

    name: str
    kind: str
    parent: str
    child: str
    position: tuple[float, float, float]
    rotation: FloatArray
    axis: tuple[float, float, float]

    def child_rotation(self, angle: float) -> FloatArray:
        """Rotation of the child frame in the parent frame at joint angle ``angle`` (rad)."""
        if self.kind == "fixed":
            return self.rotation
        return self.rotation @ axis_angle_rotation(self.axis, angle)


def axis_angle_rotation(axis: tuple[float, float, float], angle: float) -> FloatArray:
    """Rodrigues' formula: rotation by ``angle`` (rad) about the unit ``axis``."""
    x, y, z = axis
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    rotation: FloatArray = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)
    return rotation


def parse_joints(urdf_xml: str) -> list[UrdfJoint]:
    """The joints of the URDF in document order; raises UrdfVisualError for others."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise UrdfVisualError(f"robot description is not valid XML: {exc}") from None
    joints = []
    for joint in root.findall("joint"):
        name, kind = joint.get("name", ""), joint.get("type", "")
        if kind not in ("revolute", "continuous", "fixed"):
            raise UrdfVisualError(f"joint {name!r}: type {kind!r} is not drawn (revolute, fixed)")
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise UrdfVisualError(f"joint {name!r}: needs a parent and a child link")
        origin = joint.find("origin")
        xyz = _floats(origin.get("xyz", "0 0 0") if origin is not None else "0 0 0", 3, name)
        rpy = _floats(origin.get("rpy", "0 0 0") if origin is not None else "0 0 0", 3, name)
        axis_element = joint.find("axis")
        axis = _floats(
            axis_element.get("xyz", "1 0 0") if axis_element is not None else "1 0 0",
            3,
            f"joint {name!r} axis",
        )
        norm = float(np.linalg.norm(axis))
        if kind != "fixed" and norm < 1e-9:
            raise UrdfVisualError(f"joint {name!r}: zero rotation axis")
        unit = tuple(v / norm for v in axis) if norm > 0 else (1.0, 0.0, 0.0)
        joints.append(
            UrdfJoint(
                name=name,
                kind=kind,
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                position=(xyz[0], xyz[1], xyz[2]),
                rotation=rpy_to_rotation(rpy),
                axis=(unit[0], unit[1], unit[2]),
            )
        )
    return joints


def root_link(joints: list[UrdfJoint]) -> str:
    """The one link that is no joint's child; raises UrdfVisualError otherwise."""
    children = {j.child for j in joints}
    roots = sorted({j.parent for j in joints} - children)
    if len(roots) != 1:
        raise UrdfVisualError(f"robot description: expected one root link, found {roots}")
    return roots[0]


def link_paths(joints: list[UrdfJoint], root: str) -> dict[str, str]:
    """Scene-tree path of every link below ``root``: ``/robot/<root>/<child>/…``.

    Nesting the links as in the URDF makes a joint change a single rotation update.
    Raises UrdfVisualError if a link is reached twice (not a tree).
    """
    children: dict[str, list[UrdfJoint]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint)
    paths = {root: f"/robot/{root}"}
    stack = [root]
    while stack:
        link = stack.pop()
        for joint in children.get(link, []):
            if joint.child in paths:
                raise UrdfVisualError(f"link {joint.child!r} has two parents: not a tree")
            paths[joint.child] = f"{paths[link]}/{joint.child}"
            stack.append(joint.child)
    return paths
