"""The visual geometry of a URDF made of primitives (cylinder, sphere, box), per link.

The browser scene draws each link's primitives in the link frame and moves the link frames
with the poses the controller's own kinematics (pinocchio) computes, so the drawing and the
controller can never disagree about the model. Meshes are not supported: the iiwa models of
``ltsc_control.core.robot_model`` are built from primitives only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ltsc_gui_bridge.rotations import rotation_to_wxyz, rpy_to_rotation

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
