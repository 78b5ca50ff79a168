"""X3D node types, declared once: name, fields (type, access, default), containerField.

Every other module reads typed values from :class:`Node` objects built from
these declarations; none of them sees attribute strings.  Defaults follow
ISO/IEC 19775-1 (3.3 and 4.0, see ``X3D-NOTES.md``); where the two versions
differ a field carries a per-version default.

A loaded scene is a :class:`SceneGraph`: root nodes, the DEF table and the
routes.  Nothing in it changes after loading; animation produces separate
per-time values (:mod:`x3dtrace.animation.values`).

Why one module of this size: it is the table of every node type x3dtrace knows
(about 150 declarations, one line or a few each) with the few classes that read
it; split by X3D component it would scatter one table over a dozen files.
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math

from x3dtrace.model import fields as F
from x3dtrace.model.errors import FileLoc


class Access(enum.Enum):
    INIT = "initializeOnly"
    IN = "inputOnly"
    OUT = "outputOnly"
    INOUT = "inputOutput"

    @property
    def readable_at_load(self) -> bool:
        return self in (Access.INIT, Access.INOUT)


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """One field of a node type.  ``v3_default`` overrides ``default`` in X3D 3.x files."""

    name: str
    type: F.FieldType
    default: object
    access: Access
    v3_default: object = None

    def default_for(self, version: tuple[int, int]):
        if self.v3_default is not None and version < (4, 0):
            return self.type.frozen(self.v3_default)
        return self.type.frozen(self.default)


@dataclasses.dataclass(frozen=True)
class NodeType:
    """A node type: its fields, the parent field it fills by default, and its roles."""

    name: str
    fields: dict[str, FieldSpec]
    container_field: str
    roles: frozenset[str]       # e.g. {"geometry"}, {"light"}, {"grouping"}; see ROLES
    supported: bool = True      # False: accepted and ignored (documented in docs/limits.md)

    def field(self, name: str) -> FieldSpec | None:
        return self.fields.get(name)


REGISTRY: dict[str, NodeType] = {}

I, N, O, IO = Access.INIT, Access.IN, Access.OUT, Access.INOUT


def f(type_, name, default=None, access=IO, v3=None):
    return FieldSpec(name, type_, default, access, v3)


_METADATA = [f(F.SFNode, "metadata")]
_BBOX = [f(F.SFVec3f, "bboxCenter", (0, 0, 0), I), f(F.SFVec3f, "bboxSize", (-1, -1, -1), I),
         f(F.SFBool, "visible", True), f(F.SFBool, "bboxDisplay", False)]
_CHILDREN = [f(F.MFNode, "children"), f(F.MFNode, "addChildren", access=N),
             f(F.MFNode, "removeChildren", access=N)]


#: The roles a node type can declare, and what acts on them: each stage finds a node
#: type's behaviour from its roles and one registry lookup, not from its name.
ROLES = {
    "grouping": "its children are traversed (frame/flatten.py; _GROUPS for special rules)",
    "transform": "Transform's fields place its children (frame/flatten.py)",
    "inline": "its children come from another file (loader/xml.py)",
    "shape": "a Shape: appearance and geometry (frame/flatten.py)",
    "geometry": "a builder in geometry/tessellate.py BUILDERS (or lines.py, with 'lines')",
    "lines": "line or point geometry: geometry/lines.py LINE_BUILDERS, drawn as an overlay",
    "light": "a LightKind in frame/lights.py LIGHT_KINDS",
    "material": "a Shape's material (frame/appearance.py)",
    "texture": "a texture node (frame/appearance.py)",
    "viewpoint": "a bindable viewpoint (frame/flatten.py)",
    "navigation": "a bindable NavigationInfo (frame/flatten.py)",
    "background": "a bindable background (frame/flatten.py)",
    "fog": "a bindable Fog (frame/flatten.py)",
    "sensor": "a sensor (Proximity, Visibility and LoadSensor: animation/sensors.py; "
              "those driven by a user are accepted and ignored)",
    "autosensor": "a sensor that needs no user: its events are computed from the camera "
                  "and the scene (animation/sensors.py)",
    "timesensor": "evaluated in closed form (animation/timesensor.py, events.py)",
    "interpolator": "an event utility driven by events (animation/events.py)",
    "script": "declares its own fields (load/script_decl.py, animation/script.py)",
}


def declare(name, container, fields_, roles=(), supported=True, base=None):
    """Register a node type; ``base`` lists shared field groups already in ``fields_``."""
    if not set(roles) <= ROLES.keys():
        raise ValueError(f"{name}: unknown roles {sorted(set(roles) - ROLES.keys())}")
    specs = {}
    for spec in itertools.chain(_METADATA, fields_):
        specs[spec.name] = spec
    REGISTRY[name] = NodeType(name, specs, container, frozenset(roles), supported)
    return REGISTRY[name]


# -- Core, grouping, networking ------------------------------------------------
declare("WorldInfo", "children", [f(F.MFString, "info", (), I), f(F.SFString, "title", "", I)])
for _meta in ("MetadataString", "MetadataFloat", "MetadataDouble", "MetadataInteger",
              "MetadataBoolean", "MetadataSet"):
    declare(_meta, "metadata", [f(F.SFString, "name", ""), f(F.SFString, "reference", ""),
                                f(F.MFString, "value", ()), f(F.MFNode, "value_nodes")])
declare("Group", "children", _BBOX + _CHILDREN, roles={"grouping"})
declare("StaticGroup", "children", _BBOX + [f(F.MFNode, "children", access=I)], roles={"grouping"})
declare("Transform", "children", _BBOX + _CHILDREN + [
    f(F.SFVec3f, "center", (0, 0, 0)), f(F.SFRotation, "rotation", (0, 0, 1, 0)),
    f(F.SFVec3f, "scale", (1, 1, 1)), f(F.SFRotation, "scaleOrientation", (0, 0, 1, 0)),
    f(F.SFVec3f, "translation", (0, 0, 0))], roles={"grouping", "transform"})
declare("ClipPlane", "children", [f(F.SFBool, "enabled", True),
                                  f(F.SFVec4f, "plane", (0, 1, 0, 0))])
declare("Switch", "children", _BBOX + _CHILDREN + [f(F.SFInt32, "whichChoice", -1)],
        roles={"grouping"})
declare("Collision", "children", _BBOX + _CHILDREN + [
    f(F.SFBool, "enabled", True), f(F.SFNode, "proxy", access=I),
    f(F.SFTime, "collideTime", 0.0, O), f(F.SFBool, "isActive", False, O)], roles={"grouping"})
declare("Anchor", "children", _BBOX + _CHILDREN + [
    f(F.SFString, "description", ""), f(F.MFString, "parameter", ()), f(F.MFString, "url", ()),
    f(F.SFBool, "autoRefresh", False)], roles={"grouping"})
declare("LOD", "children", _BBOX + _CHILDREN + [
    f(F.SFVec3f, "center", (0, 0, 0), I), f(F.MFFloat, "range", (), I),
    f(F.SFBool, "forceTransitions", False, I), f(F.SFInt32, "level_changed", 0, O)],
    roles={"grouping"})
declare("Billboard", "children", _BBOX + _CHILDREN + [
    f(F.SFVec3f, "axisOfRotation", (0, 1, 0))], roles={"grouping"})
declare("Inline", "children", [
    f(F.SFVec3f, "bboxCenter", (0, 0, 0), I), f(F.SFVec3f, "bboxSize", (-1, -1, -1), I),
    f(F.SFBool, "load", True), f(F.MFString, "url", ()), f(F.SFBool, "visible", True),
    f(F.SFBool, "bboxDisplay", False), f(F.SFBool, "global", False),
    # Filled by the loader with the Inline file's root nodes; a file cannot set it.
    f(F.MFNode, "children", access=I)], roles={"grouping", "inline"})

# -- Shape ----------------------------------------------------------------------
declare("Shape", "children", _BBOX + [
    f(F.SFNode, "appearance"), f(F.SFNode, "geometry"), f(F.SFBool, "castShadow", True),
    f(F.SFString, "shading", "DEFAULT")], roles={"shape"})   # Castle's extension, not drawn
declare("Appearance", "appearance", [
    f(F.SFNode, "material"), f(F.SFNode, "texture"), f(F.SFNode, "textureTransform"),
    f(F.SFNode, "lineProperties"), f(F.SFNode, "fillProperties"), f(F.SFNode, "backMaterial"),
    f(F.SFString, "alphaMode", "AUTO"), f(F.SFFloat, "alphaCutoff", 0.5),
    f(F.MFNode, "shaders"), f(F.SFNode, "pointProperties"), f(F.SFNode, "acousticProperties")])
_MATERIAL_TEXTURES = [f(F.SFNode, n) for n in (
    "ambientTexture", "diffuseTexture", "emissiveTexture", "normalTexture", "occlusionTexture",
    "shininessTexture", "specularTexture")] + [f(F.SFString, n + "Mapping", "") for n in (
    "ambientTexture", "diffuseTexture", "emissiveTexture", "normalTexture", "occlusionTexture",
    "shininessTexture", "specularTexture")]
declare("Material", "material", [
    f(F.SFFloat, "ambientIntensity", 0.2), f(F.SFColor, "diffuseColor", (0.8, 0.8, 0.8)),
    f(F.SFColor, "emissiveColor", (0, 0, 0)), f(F.SFFloat, "shininess", 0.2),
    f(F.SFColor, "specularColor", (0, 0, 0)), f(F.SFFloat, "transparency", 0.0),
    f(F.SFFloat, "occlusionStrength", 1.0), f(F.SFFloat, "normalScale", 1.0)]
    + _MATERIAL_TEXTURES, roles={"material"})
declare("UnlitMaterial", "material", [
    f(F.SFColor, "emissiveColor", (1, 1, 1)), f(F.SFNode, "emissiveTexture"),
    f(F.SFString, "emissiveTextureMapping", ""), f(F.SFFloat, "normalScale", 1.0),
    f(F.SFNode, "normalTexture"), f(F.SFString, "normalTextureMapping", ""),
    f(F.SFFloat, "transparency", 0.0)], roles={"material"})
declare("PhysicalMaterial", "material", [
    f(F.SFColor, "baseColor", (1, 1, 1)), f(F.SFNode, "baseTexture"),
    f(F.SFString, "baseTextureMapping", ""), f(F.SFColor, "emissiveColor", (0, 0, 0)),
    f(F.SFNode, "emissiveTexture"), f(F.SFString, "emissiveTextureMapping", ""),
    f(F.SFFloat, "metallic", 1.0), f(F.SFNode, "metallicRoughnessTexture"),
    f(F.SFString, "metallicRoughnessTextureMapping", ""), f(F.SFFloat, "normalScale", 1.0),
    f(F.SFNode, "normalTexture"), f(F.SFString, "normalTextureMapping", ""),
    f(F.SFFloat, "occlusionStrength", 1.0), f(F.SFNode, "occlusionTexture"),
    f(F.SFString, "occlusionTextureMapping", ""), f(F.SFFloat, "roughness", 1.0),
    f(F.SFFloat, "transparency", 0.0)], roles={"material"})
declare("TwoSidedMaterial", "material", [
    f(F.SFFloat, "ambientIntensity", 0.2), f(F.SFFloat, "backAmbientIntensity", 0.2),
    f(F.SFColor, "backDiffuseColor", (0.8, 0.8, 0.8)), f(F.SFColor, "backEmissiveColor", (0, 0, 0)),
    f(F.SFFloat, "backShininess", 0.2), f(F.SFColor, "backSpecularColor", (0, 0, 0)),
    f(F.SFFloat, "backTransparency", 0.0), f(F.SFColor, "diffuseColor", (0.8, 0.8, 0.8)),
    f(F.SFColor, "emissiveColor", (0, 0, 0)), f(F.SFFloat, "shininess", 0.2),
    f(F.SFBool, "separateBackColor", False), f(F.SFColor, "specularColor", (0, 0, 0)),
    f(F.SFFloat, "transparency", 0.0)], roles={"material"})
# Line width and point size are drawn (overlay.py); line types, hatching and
# acoustics are not.
declare("LineProperties", "lineProperties", [
    f(F.SFBool, "applied", True), f(F.SFInt32, "linetype", 1),
    f(F.SFFloat, "linewidthScaleFactor", 0.0)])
declare("PointProperties", "pointProperties", [
    f(F.MFFloat, "attenuation", (1, 0, 0)), f(F.SFString, "colorMode", "TEXTURE_AND_POINT_COLOR"),
    f(F.SFFloat, "pointSizeMaxValue", 1.0), f(F.SFFloat, "pointSizeMinValue", 1.0),
    f(F.SFFloat, "pointSizeScaleFactor", 1.0)])
for _props in ("FillProperties", "AcousticProperties"):
    declare(_props, _props[0].lower() + _props[1:], [], supported=False)

# -- Textures ---------------------------------------------------------------------
declare("ImageTexture", "texture", [
    f(F.MFString, "url", ()), f(F.SFBool, "repeatS", True, I), f(F.SFBool, "repeatT", True, I),
    f(F.SFNode, "textureProperties", access=I), f(F.SFString, "description", ""),
    f(F.SFBool, "load", True), f(F.SFBool, "autoRefresh", False),
    f(F.SFBool, "autoRefreshTimeLimit", False)], roles={"texture"})
declare("PixelTexture", "texture", [
    f(F.SFImage, "image"), f(F.SFBool, "repeatS", True, I), f(F.SFBool, "repeatT", True, I),
    f(F.SFNode, "textureProperties", access=I), f(F.SFString, "description", "")],
    roles={"texture"})
declare("TextureTransform", "textureTransform", [
    f(F.SFVec2f, "center", (0, 0)), f(F.SFFloat, "rotation", 0.0), f(F.SFVec2f, "scale", (1, 1)),
    f(F.SFVec2f, "translation", (0, 0))])
declare("TextureCoordinate", "texCoord", [f(F.MFVec2f, "point", ())])
declare("MovieTexture", "texture", [
    f(F.MFString, "url", ()), f(F.SFBool, "repeatS", True, I), f(F.SFBool, "repeatT", True, I),
    f(F.SFNode, "textureProperties", access=I), f(F.SFString, "description", ""),
    f(F.SFBool, "loop", False), f(F.SFFloat, "speed", 1.0), f(F.SFFloat, "pitch", 1.0),
    f(F.SFFloat, "gain", 1.0), f(F.SFBool, "enabled", True),
    f(F.SFTime, "startTime", 0.0), f(F.SFTime, "stopTime", 0.0),
    f(F.SFTime, "pauseTime", 0.0), f(F.SFTime, "resumeTime", 0.0),
    f(F.SFBool, "load", True), f(F.SFBool, "autoRefresh", False),
    f(F.SFTime, "autoRefreshTimeLimit", 3600.0), f(F.SFTime, "duration_changed", -1.0, O),
    f(F.SFTime, "elapsedTime", 0.0, O), f(F.SFBool, "isActive", False, O),
    f(F.SFBool, "isPaused", False, O)], roles={"texture"})
# Multitexturing: the first stage is drawn (flatten.py, tessellate.py).
declare("MultiTexture", "texture", [
    f(F.SFFloat, "alpha", 1.0), f(F.SFColor, "color", (1, 1, 1)), f(F.MFString, "function", ()),
    f(F.MFString, "mode", ()), f(F.MFString, "source", ()), f(F.MFNode, "texture"),
    f(F.SFString, "description", "")], roles={"texture"})
declare("MultiTextureCoordinate", "texCoord", [f(F.MFNode, "texCoord")])
# COORD (and Castle's BOUNDS) at tessellation (tessellate.py); the camera-space modes
# per hit (materials.py); the others warn and use the default mapping.
declare("TextureCoordinateGenerator", "texCoord", [
    f(F.SFString, "mode", "SPHERE"), f(F.MFFloat, "parameter", ())])
declare("MultiTextureTransform", "textureTransform", [f(F.MFNode, "textureTransform")])
# Boundary modes are honoured (flatten.py); filters, mip generation, anisotropy and
# compression are the renderer's choice (x3dtrace always filters trilinearly).
declare("TextureProperties", "textureProperties", [
    f(F.SFFloat, "anisotropicDegree", 1.0), f(F.SFColorRGBA, "borderColor", (0, 0, 0, 0)),
    f(F.SFInt32, "borderWidth", 0), f(F.SFString, "boundaryModeS", "REPEAT"),
    f(F.SFString, "boundaryModeT", "REPEAT"), f(F.SFString, "boundaryModeR", "REPEAT"),
    f(F.SFString, "magnificationFilter", "FASTEST"),
    f(F.SFString, "minificationFilter", "FASTEST"),
    f(F.SFString, "textureCompression", "FASTEST"), f(F.SFFloat, "texturePriority", 0.0),
    f(F.SFBool, "generateMipMaps", False, I)])

# -- Geometry -------------------------------------------------------------------
declare("Box", "geometry", [f(F.SFVec3f, "size", (2, 2, 2), I), f(F.SFBool, "solid", True, I)],
        roles={"geometry"})
declare("Sphere", "geometry", [f(F.SFFloat, "radius", 1.0, I), f(F.SFBool, "solid", True, I)],
        roles={"geometry"})
declare("Cone", "geometry", [
    f(F.SFBool, "bottom", True, IO), f(F.SFFloat, "bottomRadius", 1.0, I),
    f(F.SFFloat, "height", 2.0, I), f(F.SFBool, "side", True, IO), f(F.SFBool, "solid", True, I)],
    roles={"geometry"})
declare("Cylinder", "geometry", [
    f(F.SFBool, "bottom", True, IO), f(F.SFFloat, "height", 2.0, I), f(F.SFFloat, "radius", 1.0, I),
    f(F.SFBool, "side", True, IO), f(F.SFBool, "solid", True, I), f(F.SFBool, "top", True, IO)],
    roles={"geometry"})
declare("Coordinate", "coord", [f(F.MFVec3f, "point", ())])
declare("CoordinateDouble", "coord", [f(F.MFVec3d, "point", ())])
declare("Normal", "normal", [f(F.MFVec3f, "vector", ())])
declare("Color", "color", [f(F.MFColor, "color", ())])
declare("ColorRGBA", "color", [f(F.MFColorRGBA, "color", ())])

_COMPOSED = [
    f(F.SFNode, "color"), f(F.SFNode, "coord"), f(F.SFNode, "normal"), f(F.SFNode, "texCoord"),
    f(F.MFNode, "attrib"), f(F.SFNode, "fogCoord"),
    f(F.SFBool, "ccw", True, I), f(F.SFBool, "colorPerVertex", True, I),
    f(F.SFBool, "normalPerVertex", True, I), f(F.SFBool, "solid", True, I)]
declare("IndexedFaceSet", "geometry", _COMPOSED + [
    f(F.MFInt32, "set_colorIndex", access=N), f(F.MFInt32, "set_coordIndex", access=N),
    f(F.MFInt32, "set_normalIndex", access=N), f(F.MFInt32, "set_texCoordIndex", access=N),
    f(F.MFInt32, "colorIndex", (), I), f(F.SFBool, "convex", True, I),
    f(F.MFInt32, "coordIndex", (), I), f(F.SFFloat, "creaseAngle", 0.0, I),
    f(F.MFInt32, "normalIndex", (), I), f(F.MFInt32, "texCoordIndex", (), I)],
    roles={"geometry"})
declare("TriangleSet", "geometry", _COMPOSED, roles={"geometry"})
declare("IndexedTriangleSet", "geometry", _COMPOSED + [
    f(F.MFInt32, "set_index", access=N), f(F.MFInt32, "index", (), I)], roles={"geometry"})
declare("TriangleStripSet", "geometry", _COMPOSED + [f(F.MFInt32, "stripCount", ())],
        roles={"geometry"})
declare("IndexedTriangleStripSet", "geometry", _COMPOSED + [
    f(F.MFInt32, "set_index", access=N), f(F.MFInt32, "index", (), I)], roles={"geometry"})
declare("TriangleFanSet", "geometry", _COMPOSED + [f(F.MFInt32, "fanCount", ())],
        roles={"geometry"})
declare("IndexedTriangleFanSet", "geometry", _COMPOSED + [
    f(F.MFInt32, "set_index", access=N), f(F.MFInt32, "index", (), I)], roles={"geometry"})

# -- Lights -------------------------------------------------------------------------
_LIGHT = [f(F.SFFloat, "ambientIntensity", 0.0), f(F.SFColor, "color", (1, 1, 1)),
          f(F.SFFloat, "intensity", 1.0), f(F.SFBool, "on", True),
          f(F.SFBool, "shadows", False), f(F.SFFloat, "shadowIntensity", 1.0)]
declare("DirectionalLight", "children", _LIGHT + [
    f(F.SFVec3f, "direction", (0, 0, -1)), f(F.SFBool, "global", False)], roles={"light"})
_POINTLIKE = [f(F.SFVec3f, "attenuation", (1, 0, 0)), f(F.SFVec3f, "location", (0, 0, 0)),
              f(F.SFFloat, "radius", 100.0), f(F.SFBool, "global", True)]
declare("PointLight", "children", _LIGHT + _POINTLIKE, roles={"light"})
declare("SpotLight", "children", _LIGHT + _POINTLIKE + [
    f(F.SFVec3f, "direction", (0, 0, -1)),
    # X3D 4.0 defaults; X3D 3.x (and VRML97) defaults per X3D-NOTES.md section 1.4.
    f(F.SFFloat, "beamWidth", 3 * math.pi / 16, v3=math.pi / 2),
    f(F.SFFloat, "cutOffAngle", math.pi / 2, v3=math.pi / 4)], roles={"light"})

# -- Environment, viewpoints --------------------------------------------------------
_BINDABLE = [f(F.SFBool, "set_bind", access=N), f(F.SFTime, "bindTime", 0.0, O),
             f(F.SFBool, "isBound", False, O)]
_VIEWPOINT = _BINDABLE + [
    f(F.SFVec3f, "centerOfRotation", (0, 0, 0)), f(F.SFString, "description", ""),
    f(F.SFBool, "jump", True), f(F.SFRotation, "orientation", (0, 0, 1, 0)),
    f(F.SFVec3f, "position", (0, 0, 10)), f(F.SFBool, "retainUserOffsets", False),
    f(F.SFFloat, "nearDistance", -1.0), f(F.SFFloat, "farDistance", -1.0),
    f(F.SFBool, "viewAll", False), f(F.SFNode, "navigationInfo")]
declare("Viewpoint", "children", _VIEWPOINT + [f(F.SFFloat, "fieldOfView", math.pi / 4)],
        roles={"viewpoint"})
declare("OrthoViewpoint", "children", _VIEWPOINT + [f(F.MFFloat, "fieldOfView", (-1, -1, 1, 1))],
        roles={"viewpoint"})
declare("NavigationInfo", "children", _BINDABLE + [
    f(F.MFFloat, "avatarSize", (0.25, 1.6, 0.75)), f(F.SFBool, "headlight", True),
    f(F.SFFloat, "speed", 1.0), f(F.MFString, "type", ("EXAMINE", "ANY")),
    f(F.SFFloat, "visibilityLimit", 0.0), f(F.MFString, "transitionType", ("LINEAR",)),
    f(F.SFTime, "transitionTime", 1.0), f(F.SFBool, "transitionComplete", False, O)],
    roles={"navigation"})
declare("Background", "children", _BINDABLE + [
    f(F.MFFloat, "groundAngle", ()), f(F.MFColor, "groundColor", ()),
    f(F.MFFloat, "skyAngle", ()), f(F.MFColor, "skyColor", ((0, 0, 0),)),
    f(F.SFFloat, "transparency", 0.0)] + [f(F.MFString, n + "Url", ()) for n in (
        "back", "bottom", "front", "left", "right", "top")], roles={"background"})
declare("TextureBackground", "children", _BINDABLE + [
    f(F.MFFloat, "groundAngle", ()), f(F.MFColor, "groundColor", ()),
    f(F.MFFloat, "skyAngle", ()), f(F.MFColor, "skyColor", ((0, 0, 0),)),
    f(F.SFFloat, "transparency", 0.0)] + [f(F.SFNode, n + "Texture") for n in (
        "back", "bottom", "front", "left", "right", "top")], roles={"background"})
declare("LocalFog", "children", [
    f(F.SFColor, "color", (1, 1, 1)), f(F.SFBool, "enabled", True),
    f(F.SFString, "fogType", "LINEAR"), f(F.SFFloat, "visibilityRange", 0.0)])
declare("Fog", "children", _BINDABLE + [
    f(F.SFColor, "color", (1, 1, 1)), f(F.SFString, "fogType", "LINEAR"),
    f(F.SFFloat, "visibilityRange", 0.0)], roles={"fog"})

# -- Time and interpolation (evaluated by animate.py) --------------------------------
declare("TimeSensor", "children", [
    f(F.SFTime, "cycleInterval", 1.0), f(F.SFBool, "enabled", True), f(F.SFBool, "loop", False),
    f(F.SFTime, "pauseTime", 0.0), f(F.SFTime, "resumeTime", 0.0),
    f(F.SFTime, "startTime", 0.0), f(F.SFTime, "stopTime", 0.0),
    f(F.SFTime, "cycleTime", 0.0, O), f(F.SFTime, "elapsedTime", 0.0, O),
    f(F.SFFloat, "fraction_changed", 0.0, O), f(F.SFBool, "isActive", False, O),
    f(F.SFBool, "isPaused", False, O), f(F.SFTime, "time", 0.0, O),
    f(F.SFString, "description", "")], roles={"sensor", "timesensor"})

_INTERPOLATORS = {
    "ScalarInterpolator": (F.MFFloat, F.SFFloat),
    "PositionInterpolator": (F.MFVec3f, F.SFVec3f),
    "PositionInterpolator2D": (F.MFVec2f, F.SFVec2f),
    "ColorInterpolator": (F.MFColor, F.SFColor),
    "OrientationInterpolator": (F.MFRotation, F.SFRotation),
    "CoordinateInterpolator": (F.MFVec3f, F.MFVec3f),
    "CoordinateInterpolator2D": (F.MFVec2f, F.MFVec2f),
    "NormalInterpolator": (F.MFVec3f, F.MFVec3f),
    "SplinePositionInterpolator": (F.MFVec3f, F.SFVec3f),
    "SplinePositionInterpolator2D": (F.MFVec2f, F.SFVec2f),
    "SplineScalarInterpolator": (F.MFFloat, F.SFFloat),
    "SquadOrientationInterpolator": (F.MFRotation, F.SFRotation),
}
for _name, (_values, _out) in _INTERPOLATORS.items():
    _fields = [f(F.SFFloat, "set_fraction", access=N), f(F.MFFloat, "key", ()),
               f(_values, "keyValue", ()), f(_out, "value_changed", None, O)]
    if _name.startswith("Spline"):
        _fields += [f(F.SFBool, "closed", False), f(_values, "keyVelocity", ()),
                    f(F.SFBool, "normalizeVelocity", False)]
    if _name.startswith("Squad"):
        _fields += [f(F.SFBool, "normalizeVelocity", False)]
    declare(_name, "children", _fields, roles={"interpolator"})
declare("EaseInEaseOut", "children", [
    f(F.SFFloat, "set_fraction", access=N), f(F.MFVec2f, "easeInEaseOut", ()),
    f(F.MFFloat, "key", ()), f(F.SFFloat, "modifiedFraction_changed", 0.0, O)],
    roles={"interpolator"})
declare("BooleanSequencer", "children", [
    f(F.SFFloat, "set_fraction", access=N), f(F.SFBool, "next", access=N),
    f(F.SFBool, "previous", access=N), f(F.MFFloat, "key", ()), f(F.MFBool, "keyValue", ()),
    f(F.SFBool, "value_changed", False, O)], roles={"interpolator"})
declare("IntegerSequencer", "children", [
    f(F.SFFloat, "set_fraction", access=N), f(F.SFBool, "next", access=N),
    f(F.SFBool, "previous", access=N), f(F.MFFloat, "key", ()), f(F.MFInt32, "keyValue", ()),
    f(F.SFInt32, "value_changed", 0, O)], roles={"interpolator"})
declare("BooleanFilter", "children", [
    f(F.SFBool, "set_boolean", access=N), f(F.SFBool, "inputFalse", False, O),
    f(F.SFBool, "inputNegate", False, O), f(F.SFBool, "inputTrue", False, O)],
    roles={"interpolator"})
declare("BooleanToggle", "children", [
    f(F.SFBool, "set_boolean", access=N), f(F.SFBool, "toggle", False)], roles={"interpolator"})
declare("TimeTrigger", "children", [
    f(F.SFBool, "set_boolean", access=N), f(F.SFTime, "triggerTime", 0.0, O)],
    roles={"interpolator"})
declare("BooleanTrigger", "children", [
    f(F.SFTime, "set_triggerTime", access=N), f(F.SFBool, "triggerTrue", False, O)],
    roles={"interpolator"})
declare("IntegerTrigger", "children", [
    f(F.SFBool, "set_boolean", access=N), f(F.SFInt32, "integerKey", -1),
    f(F.SFInt32, "triggerValue", 0, O)], roles={"interpolator"})


# -- Issue 8: Text, Extrusion, ElevationGrid, Geometry2D, lines and points, quads,
# sensors and sound (accepted and ignored) ------------------------------------------
#: Line and point geometry (IndexedLineSet, LineSet, PointSet, Arc2D, Circle2D,
#: Polyline2D, Polypoint2D) becomes an ``x3dtrace.geometry.lines.LineMesh`` for an overlay
#: pass (``x3dtrace/overlay.py``), which draws it over the traced image.
LINES_DRAWN = True

declare("FontStyle", "fontStyle", [
    f(F.MFString, "family", ("SERIF",)), f(F.SFBool, "horizontal", True),
    f(F.MFString, "justify", ("BEGIN",)), f(F.SFString, "language", ""),
    f(F.SFBool, "leftToRight", True), f(F.SFFloat, "size", 1.0), f(F.SFFloat, "spacing", 1.0),
    f(F.SFString, "style", "PLAIN"), f(F.SFBool, "topToBottom", True)])
declare("ScreenFontStyle", "fontStyle", [
    f(F.MFString, "family", ("SERIF",)), f(F.SFBool, "horizontal", True),
    f(F.MFString, "justify", ("BEGIN",)), f(F.SFString, "language", ""),
    f(F.SFBool, "leftToRight", True), f(F.SFFloat, "pointSize", 12.0),
    f(F.SFFloat, "spacing", 1.0), f(F.SFString, "style", "PLAIN"),
    f(F.SFBool, "topToBottom", True)], supported=False)
declare("Text", "geometry", [
    f(F.SFNode, "fontStyle"), f(F.MFFloat, "length", ()), f(F.SFFloat, "maxExtent", 0.0),
    f(F.MFString, "string", ()), f(F.MFVec2f, "lineBounds", (), O),
    f(F.SFVec3f, "origin", (0, 0, 0), O), f(F.SFVec2f, "textBounds", (0, 0), O),
    f(F.SFBool, "solid", False, I)], roles={"geometry"})

declare("Extrusion", "geometry", [
    f(F.MFVec2f, "set_crossSection", access=N), f(F.MFRotation, "set_orientation", access=N),
    f(F.MFVec2f, "set_scale", access=N), f(F.MFVec3f, "set_spine", access=N),
    f(F.SFBool, "beginCap", True, I), f(F.SFBool, "ccw", True, I), f(F.SFBool, "convex", True, I),
    f(F.SFFloat, "creaseAngle", 0.0, I),
    f(F.MFVec2f, "crossSection", ((1, 1), (1, -1), (-1, -1), (-1, 1), (1, 1)), I),
    f(F.SFBool, "endCap", True, I), f(F.MFRotation, "orientation", ((0, 0, 1, 0),), I),
    f(F.MFVec2f, "scale", ((1, 1),), I), f(F.SFBool, "solid", True, I),
    f(F.MFVec3f, "spine", ((0, 0, 0), (0, 1, 0)), I)], roles={"geometry"})
declare("ElevationGrid", "geometry", [
    f(F.SFNode, "color"), f(F.SFNode, "normal"), f(F.SFNode, "texCoord"),
    f(F.SFNode, "fogCoord"), f(F.MFNode, "attrib"), f(F.MFFloat, "set_height", access=N),
    f(F.SFBool, "ccw", True, I), f(F.SFBool, "colorPerVertex", True, I),
    f(F.SFFloat, "creaseAngle", 0.0, I), f(F.MFFloat, "height", (), I),
    f(F.SFBool, "normalPerVertex", True, I), f(F.SFBool, "solid", True, I),
    f(F.SFInt32, "xDimension", 0, I), f(F.SFFloat, "xSpacing", 1.0, I),
    f(F.SFInt32, "zDimension", 0, I), f(F.SFFloat, "zSpacing", 1.0, I)], roles={"geometry"})

# CADGeometry quads: the triangle sets' fields and rules, four corners a face.
declare("QuadSet", "geometry", _COMPOSED, roles={"geometry"})
declare("IndexedQuadSet", "geometry", _COMPOSED + [
    f(F.MFInt32, "set_index", access=N), f(F.MFInt32, "index", (), I)], roles={"geometry"})

# Geometry2D (clause 14): filled nodes are triangle meshes in z = 0.
declare("ArcClose2D", "geometry", [
    f(F.SFString, "closureType", "PIE", I), f(F.SFFloat, "endAngle", math.pi / 2, I),
    f(F.SFFloat, "radius", 1.0, I), f(F.SFBool, "solid", False, I),
    f(F.SFFloat, "startAngle", 0.0, I)], roles={"geometry"})
declare("Disk2D", "geometry", [
    f(F.SFFloat, "innerRadius", 0.0, I), f(F.SFFloat, "outerRadius", 1.0, I),
    f(F.SFBool, "solid", False, I)], roles={"geometry"})
declare("Rectangle2D", "geometry", [f(F.SFVec2f, "size", (2, 2), I),
                                    f(F.SFBool, "solid", False, I)], roles={"geometry"})
declare("TriangleSet2D", "geometry", [f(F.MFVec2f, "vertices", ()),
                                      f(F.SFBool, "solid", False, I)], roles={"geometry"})
# Lines and points (x3dtrace.geometry.lines.LineMesh).
_LINES = {"geometry", "lines"}
declare("Arc2D", "geometry", [
    f(F.SFFloat, "endAngle", math.pi / 2, I), f(F.SFFloat, "radius", 1.0, I),
    f(F.SFFloat, "startAngle", 0.0, I)], roles=_LINES, supported=LINES_DRAWN)
declare("Circle2D", "geometry", [f(F.SFFloat, "radius", 1.0, I)], roles=_LINES,
        supported=LINES_DRAWN)
declare("Polyline2D", "geometry", [f(F.MFVec2f, "lineSegments", (), I)], roles=_LINES,
        supported=LINES_DRAWN)
declare("Polypoint2D", "geometry", [f(F.MFVec2f, "point", ())], roles=_LINES,
        supported=LINES_DRAWN)
_LINE_PROPERTIES = [f(F.MFNode, "attrib"), f(F.SFNode, "color"), f(F.SFNode, "coord"),
                    f(F.SFNode, "fogCoord"), f(F.SFNode, "normal")]
declare("IndexedLineSet", "geometry", _LINE_PROPERTIES + [
    f(F.MFInt32, "set_colorIndex", access=N), f(F.MFInt32, "set_coordIndex", access=N),
    f(F.MFInt32, "colorIndex", (), I), f(F.SFBool, "colorPerVertex", True, I),
    f(F.MFInt32, "coordIndex", (), I)], roles=_LINES, supported=LINES_DRAWN)
declare("LineSet", "geometry", _LINE_PROPERTIES + [f(F.MFInt32, "vertexCount", ())],
        roles=_LINES, supported=LINES_DRAWN)
declare("PointSet", "geometry", _LINE_PROPERTIES, roles=_LINES, supported=LINES_DRAWN)

# Sensors and sound: accepted and ignored (a still frame has no user, no audio),
# declared with their real fields so ROUTEs from and to them validate; ProximitySensor,
# VisibilitySensor and LoadSensor need no user and send their events
# (animation/sensors.py, animation/history.py).
_SENSOR = [f(F.SFString, "description", ""), f(F.SFBool, "enabled", True),
           f(F.SFBool, "isActive", False, O)]
_POINTING = _SENSOR + [f(F.SFBool, "isOver", False, O)]
_DRAG = _POINTING + [f(F.SFBool, "autoOffset", True), f(F.SFVec3f, "trackPoint_changed", (0, 0, 0), O)]
_REGION = _SENSOR + [f(F.SFVec3f, "center", (0, 0, 0)), f(F.SFVec3f, "size", (0, 0, 0)),
                     f(F.SFTime, "enterTime", 0.0, O), f(F.SFTime, "exitTime", 0.0, O)]
_IGNORED = {"sensor"}
_NO_USER = {"sensor", "autosensor"}     # events from the camera and the scene
# -- H-Anim (ISO/IEC 19774): joints and sites are transforms, segments groups; the
# humanoid draws its skeleton and its skin (in the bind pose: skinning is not applied).
_HANIM_TRANSFORM = [
    f(F.SFVec3f, "center", (0, 0, 0)), f(F.SFRotation, "rotation", (0, 0, 1, 0)),
    f(F.SFVec3f, "scale", (1, 1, 1)), f(F.SFRotation, "scaleOrientation", (0, 0, 1, 0)),
    f(F.SFVec3f, "translation", (0, 0, 0)), f(F.SFString, "name", ""),
    f(F.SFString, "description", "")]
declare("HAnimHumanoid", "children", _BBOX + _HANIM_TRANSFORM + [
    f(F.MFString, "info", ()), f(F.MFRotation, "jointBindingPositions", ()),
    f(F.MFRotation, "jointBindingRotations", ()), f(F.MFVec3f, "jointBindingScales", ()),
    f(F.MFNode, "joints"), f(F.SFInt32, "loa", -1), f(F.MFNode, "motions"),
    f(F.MFBool, "motionsEnabled", ()), f(F.MFNode, "segments"), f(F.MFNode, "sites"),
    f(F.SFString, "skeletalConfiguration", "BASIC"), f(F.MFNode, "skeleton"),
    f(F.MFNode, "skin"), f(F.SFNode, "skinBindingCoords"), f(F.SFNode, "skinBindingNormals"),
    f(F.SFNode, "skinCoord"), f(F.SFNode, "skinNormal"), f(F.SFString, "version", "2.0"),
    f(F.MFNode, "viewpoints")], roles={"grouping", "transform"})
declare("HAnimJoint", "children", _BBOX + _CHILDREN + _HANIM_TRANSFORM + [
    f(F.MFNode, "displacers"), f(F.SFRotation, "limitOrientation", (0, 0, 1, 0)),
    f(F.MFFloat, "llimit", ()), f(F.MFInt32, "skinCoordIndex", ()),
    f(F.MFFloat, "skinCoordWeight", ()), f(F.MFFloat, "stiffness", (0, 0, 0)),
    f(F.MFFloat, "ulimit", ())], roles={"grouping", "transform"})
declare("HAnimSegment", "children", _BBOX + _CHILDREN + [
    f(F.SFVec3f, "centerOfMass", (0, 0, 0)), f(F.SFNode, "coord"),
    f(F.SFString, "description", ""), f(F.MFNode, "displacers"), f(F.SFFloat, "mass", 0.0),
    f(F.MFFloat, "momentsOfInertia", (0,) * 9), f(F.SFString, "name", "")],
    roles={"grouping"})
declare("HAnimSite", "children", _BBOX + _CHILDREN + _HANIM_TRANSFORM,
        roles={"grouping", "transform"})
declare("HAnimDisplacer", "displacers", [
    f(F.MFInt32, "coordIndex", (), I), f(F.SFString, "description", ""),
    f(F.MFVec3f, "displacements", ()), f(F.SFString, "name", ""), f(F.SFFloat, "weight", 0.0)])

# Scripting: each Script node adds its own declared fields (x3dtrace.loader.script_decl.ScriptType).
declare("Script", "children", [
    f(F.MFString, "url", ()), f(F.SFBool, "directOutput", False, I),
    f(F.SFBool, "mustEvaluate", False, I), f(F.SFBool, "load", True),
    f(F.SFTime, "autoRefresh", 0.0), f(F.SFTime, "autoRefreshTimeLimit", 3600.0),
    f(F.SFString, "description", "")], roles={"script"})
declare("TouchSensor", "children", _POINTING + [
    f(F.SFVec3f, "hitNormal_changed", (0, 0, 0), O), f(F.SFVec3f, "hitPoint_changed", (0, 0, 0), O),
    f(F.SFVec2f, "hitTexCoord_changed", (0, 0), O), f(F.SFTime, "touchTime", 0.0, O)],
    roles=_IGNORED)
declare("PlaneSensor", "children", _DRAG + [
    f(F.SFRotation, "axisRotation", (0, 0, 1, 0)), f(F.SFVec2f, "maxPosition", (-1, -1)),
    f(F.SFVec2f, "minPosition", (0, 0)), f(F.SFVec3f, "offset", (0, 0, 0)),
    f(F.SFVec3f, "translation_changed", (0, 0, 0), O)], roles=_IGNORED)
declare("SphereSensor", "children", _DRAG + [
    f(F.SFRotation, "offset", (0, 1, 0, 0)), f(F.SFRotation, "rotation_changed", (0, 0, 1, 0), O)],
    roles=_IGNORED)
declare("CylinderSensor", "children", _DRAG + [
    f(F.SFRotation, "axisRotation", (0, 0, 1, 0)), f(F.SFFloat, "diskAngle", math.pi / 12),
    f(F.SFFloat, "maxAngle", -1.0), f(F.SFFloat, "minAngle", 0.0), f(F.SFFloat, "offset", 0.0),
    f(F.SFRotation, "rotation_changed", (0, 0, 1, 0), O)], roles=_IGNORED)
declare("ProximitySensor", "children", _REGION + [
    f(F.SFVec3f, "centerOfRotation_changed", (0, 0, 0), O),
    f(F.SFRotation, "orientation_changed", (0, 0, 1, 0), O),
    f(F.SFVec3f, "position_changed", (0, 0, 0), O)], roles=_NO_USER)
declare("TransformSensor", "children", _REGION + [
    f(F.SFRotation, "orientation_changed", (0, 0, 1, 0), O), f(F.SFVec3f, "position_changed", (0, 0, 0), O),
    f(F.SFNode, "targetObject")], roles=_IGNORED)
declare("VisibilitySensor", "children", _REGION, roles=_NO_USER)
declare("KeySensor", "children", _SENSOR + [
    f(F.SFInt32, "actionKeyPress", 0, O), f(F.SFInt32, "actionKeyRelease", 0, O),
    f(F.SFBool, "altKey", False, O), f(F.SFBool, "controlKey", False, O),
    f(F.SFString, "keyPress", "", O), f(F.SFString, "keyRelease", "", O),
    f(F.SFBool, "shiftKey", False, O)], roles=_IGNORED)
declare("StringSensor", "children", _SENSOR + [
    f(F.SFBool, "deletionAllowed", True), f(F.SFString, "enteredText", "", O),
    f(F.SFString, "finalText", "", O)], roles=_IGNORED)
declare("LoadSensor", "children", _SENSOR + [
    f(F.SFTime, "timeOut", 0.0), f(F.MFNode, "watchList"), f(F.SFBool, "isLoaded", False, O),
    f(F.SFTime, "loadTime", 0.0, O), f(F.SFFloat, "progress", 0.0, O)], roles=_NO_USER)
declare("Sound", "children", [
    f(F.SFString, "description", ""), f(F.SFVec3f, "direction", (0, 0, 1)),
    f(F.SFBool, "enabled", True), f(F.SFFloat, "intensity", 1.0),
    f(F.SFVec3f, "location", (0, 0, 0)), f(F.SFFloat, "maxBack", 10.0),
    f(F.SFFloat, "maxFront", 10.0), f(F.SFFloat, "minBack", 1.0), f(F.SFFloat, "minFront", 1.0),
    f(F.SFFloat, "priority", 0.0), f(F.SFNode, "source"), f(F.SFBool, "spatialize", True, I)],
    roles=_IGNORED)
declare("AudioClip", "source", [
    f(F.SFString, "description", ""), f(F.SFBool, "enabled", True), f(F.SFFloat, "gain", 1.0),
    f(F.SFBool, "load", True), f(F.SFBool, "loop", False), f(F.SFTime, "pauseTime", 0.0),
    f(F.SFFloat, "pitch", 1.0), f(F.SFTime, "resumeTime", 0.0), f(F.SFTime, "startTime", 0.0),
    f(F.SFTime, "stopTime", 0.0), f(F.MFString, "url", ()), f(F.SFTime, "autoRefresh", 0.0),
    f(F.SFTime, "autoRefreshTimeLimit", 3600.0), f(F.SFTime, "duration_changed", 0.0, O),
    f(F.SFTime, "elapsedTime", 0.0, O), f(F.SFBool, "isActive", False, O),
    f(F.SFBool, "isPaused", False, O)], roles=_IGNORED)


# -- Instances ------------------------------------------------------------------------
_DEFAULTS: dict[tuple[str, tuple[int, int]], dict] = {}


def _defaults(type_: NodeType, version: tuple[int, int]) -> dict:
    """Default values of a type's stored fields (not inputOnly/outputOnly events).

    Memoised per (type, version); the values are immutable, so sharing is safe.
    """
    key = (type_.name, version >= (4, 0))
    if key not in _DEFAULTS:
        _DEFAULTS[key] = {name: spec.default_for(version) for name, spec in type_.fields.items()
                          if spec.access.readable_at_load}
    return _DEFAULTS[key]


class Node:
    """One node of a loaded scene: its type, typed field values, DEF name and location.

    ``node["radius"]`` gives the value as loaded (or the declared default).
    Field values are never reassigned after loading.
    """

    __slots__ = ("type", "values", "def_name", "loc", "serial")
    _serials = itertools.count()

    def __init__(self, type_: NodeType, values: dict, def_name: str | None, loc: FileLoc,
                 version: tuple[int, int] = (4, 0)):
        self.type = type_
        full = dict(_defaults(type_, version))
        full.update(values)
        self.values = full
        self.def_name = def_name
        self.loc = loc
        self.serial = next(Node._serials)

    def __getitem__(self, name: str):
        return self.values[name]

    @property
    def type_name(self) -> str:
        return self.type.name

    def label(self) -> str:
        """``Transform 'esfera'`` style name for messages."""
        return f"{self.type.name} {self.def_name!r}" if self.def_name else self.type.name

    def __repr__(self) -> str:
        return f"<{self.label()} at {self.loc}>"

    def children_nodes(self):
        """All child nodes, in field order (for traversals)."""
        for spec in self.type.fields.values():
            if spec.type.is_node and spec.access is not Access.IN:
                value = self.values.get(spec.name)
                if spec.type.multi:
                    yield from value
                elif value is not None:
                    yield value


@dataclasses.dataclass(frozen=True)
class Route:
    """``ROUTE from_node.from_field TO to_node.to_field``, resolved to field names."""

    from_node: Node
    from_field: str
    to_node: Node
    to_field: str
    loc: FileLoc


@dataclasses.dataclass(frozen=True)
class SceneGraph:
    """A loaded X3D file: ``roots`` (the Scene's children), DEF table, routes.

    ``unrendered`` holds nodes outside the transformation hierarchy that still
    take part in events: a prototype body's nodes after its first (ISO/IEC
    19775-1 4.4.4.2), e.g. its TimeSensor and interpolators.  :meth:`walk`
    visits them; rendering, which starts from ``roots``, does not.

    ``files`` records every file loading read, as the loader opened it: one
    :class:`~x3dtrace.model.urls.FileRead` (resolved path, the URL naming it, where)
    per file and URL: the scene file, Inline and ExternProto files, Script ``.js``
    files.  Texture images are read later, by rendering
    (:meth:`x3dtrace.scene.Scene.files` lists both).
    """

    path: str
    version: tuple[int, int]
    roots: tuple[Node, ...]
    defs: dict[str, Node]
    routes: tuple[Route, ...]
    unrendered: tuple[Node, ...] = ()
    files: tuple = ()

    def node(self, def_name: str) -> Node:
        return self.defs[def_name]

    def walk(self):
        """Every node once, pre-order (DEF/USE instances once), then ``unrendered``."""
        seen = set()
        stack = list(reversed(self.roots + self.unrendered))
        while stack:
            node = stack.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            yield node
            stack.extend(reversed(list(node.children_nodes())))
