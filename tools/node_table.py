#!/usr/bin/env python3
"""Print the table (docs/nodes.md) of X3D node types and what x3dtrace does with each.

    python tools/node_table.py [--undeclared-only | --declared-only]

The status of every node type in ``x3dtrace.model.nodes.REGISTRY`` is derived from
its declaration, not kept by hand:

* **unsupported (warns)**: declared with ``supported=False``; loading warns
  "<Name> is not rendered yet; ignored" and the node has no effect.
* **accepted and ignored**: supported, but nothing in a still frame depends
  on it: its roles are only ``sensor`` (interactive sensors, sound), it is
  metadata (containerField ``metadata``) or pure information (WorldInfo), or
  it is a geometry node that no tessellation builder handles.
* **rendered**: everything else: drawn (geometry, appearance, lights,
  viewpoints, backgrounds…) or evaluated for animation (TimeSensor, the sensors
  that need no user (role ``autosensor``),
  interpolators, sequencers, event utilities).

Then the X3D 4.0 node types (ISO/IEC 19775-1:2023, listed per component in
:data:`X3D4_NODES` below) that are not declared at all: a file that uses one
gets an "unknown node" warning and the node is dropped.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from x3dtrace.geometry import tessellate
from x3dtrace.model.nodes import REGISTRY, NodeType

#: X3D 4.0 node types by component (ISO/IEC 19775-1:2023, clauses 7–42).
X3D4_NODES: dict[str, tuple[str, ...]] = {
    "Core": ("MetadataBoolean", "MetadataDouble", "MetadataFloat", "MetadataInteger",
             "MetadataSet", "MetadataString", "WorldInfo"),
    "Time": ("TimeSensor",),
    "Networking": ("Anchor", "Inline", "LoadSensor"),
    "Grouping": ("Group", "StaticGroup", "Switch", "Transform"),
    "Rendering": ("ClipPlane", "Color", "ColorRGBA", "Coordinate", "CoordinateDouble",
                  "IndexedLineSet", "IndexedTriangleFanSet", "IndexedTriangleSet",
                  "IndexedTriangleStripSet", "LineSet", "Normal", "PointSet", "TriangleFanSet",
                  "TriangleSet", "TriangleStripSet"),
    "Shape": ("AcousticProperties", "Appearance", "FillProperties", "LineProperties",
              "Material", "PhysicalMaterial", "PointProperties", "Shape", "TwoSidedMaterial",
              "UnlitMaterial"),
    "Geometry3D": ("Box", "Cone", "Cylinder", "ElevationGrid", "Extrusion", "IndexedFaceSet",
                   "Sphere"),
    "Geometry2D": ("Arc2D", "ArcClose2D", "Circle2D", "Disk2D", "Polyline2D", "Polypoint2D",
                   "Rectangle2D", "TriangleSet2D"),
    "Text": ("FontStyle", "Text"),
    "Sound": ("Analyser", "AudioClip", "AudioDestination", "BiquadFilter", "BufferAudioSource",
              "ChannelMerger", "ChannelSelector", "ChannelSplitter", "Convolver", "Delay",
              "DynamicsCompressor", "Gain", "ListenerPointSource", "MicrophoneSource",
              "OscillatorSource", "PeriodicWave", "Sound", "SpatialSound",
              "StreamAudioDestination", "StreamAudioSource", "WaveShaper"),
    "Lighting": ("DirectionalLight", "EnvironmentLight", "PointLight", "SpotLight"),
    "Texturing": ("ImageTexture", "MovieTexture", "MultiTexture", "MultiTextureCoordinate",
                  "MultiTextureTransform", "PixelTexture", "TextureCoordinate",
                  "TextureCoordinateGenerator", "TextureProperties", "TextureTransform"),
    "Interpolation": ("ColorInterpolator", "CoordinateInterpolator", "CoordinateInterpolator2D",
                      "EaseInEaseOut", "NormalInterpolator", "OrientationInterpolator",
                      "PositionInterpolator", "PositionInterpolator2D", "ScalarInterpolator",
                      "SplinePositionInterpolator", "SplinePositionInterpolator2D",
                      "SplineScalarInterpolator", "SquadOrientationInterpolator"),
    "Pointing device sensor": ("CylinderSensor", "PlaneSensor", "SphereSensor", "TouchSensor"),
    "Key device sensor": ("KeySensor", "StringSensor"),
    "Environmental sensor": ("ProximitySensor", "TransformSensor", "VisibilitySensor"),
    "Navigation": ("Billboard", "Collision", "LOD", "NavigationInfo", "OrthoViewpoint",
                   "Viewpoint", "ViewpointGroup"),
    "Environmental effects": ("Background", "Fog", "FogCoordinate", "LocalFog",
                              "TextureBackground"),
    "Geospatial": ("GeoCoordinate", "GeoElevationGrid", "GeoLOD", "GeoLocation", "GeoMetadata",
                   "GeoOrigin", "GeoPositionInterpolator", "GeoProximitySensor",
                   "GeoTouchSensor", "GeoTransform", "GeoViewpoint"),
    "H-Anim": ("HAnimDisplacer", "HAnimHumanoid", "HAnimJoint", "HAnimMotion", "HAnimSegment",
               "HAnimSite"),
    "NURBS": ("Contour2D", "ContourPolyline2D", "NurbsCurve", "NurbsCurve2D",
              "NurbsOrientationInterpolator", "NurbsPatchSurface", "NurbsPositionInterpolator",
              "NurbsSet", "NurbsSurfaceInterpolator", "NurbsSweptSurface", "NurbsSwungSurface",
              "NurbsTextureCoordinate", "NurbsTrimmedSurface"),
    "DIS": ("DISEntityManager", "DISEntityTypeMapping", "EspduTransform", "ReceiverPdu",
            "SignalPdu", "TransmitterPdu"),
    "Scripting": ("Script",),
    "Event utilities": ("BooleanFilter", "BooleanSequencer", "BooleanToggle", "BooleanTrigger",
                        "IntegerSequencer", "IntegerTrigger", "TimeTrigger"),
    "Programmable shaders": ("ComposedShader", "FloatVertexAttribute", "Matrix3VertexAttribute",
                             "Matrix4VertexAttribute", "PackagedShader", "ProgramShader",
                             "ShaderPart", "ShaderProgram"),
    "CAD geometry": ("CADAssembly", "CADFace", "CADLayer", "CADPart", "IndexedQuadSet",
                     "QuadSet"),
    "Texturing3D": ("ComposedTexture3D", "ImageTexture3D", "PixelTexture3D",
                    "TextureCoordinate3D", "TextureCoordinate4D", "TextureTransform3D",
                    "TextureTransformMatrix3D"),
    "Cube map environmental texturing": ("ComposedCubeMapTexture", "GeneratedCubeMapTexture",
                                         "ImageCubeMapTexture"),
    "Layering": ("Layer", "LayerSet", "Viewport"),
    "Layout": ("Layout", "LayoutGroup", "LayoutLayer", "ScreenFontStyle", "ScreenGroup"),
    "Rigid body physics": ("BallJoint", "CollidableOffset", "CollidableShape",
                           "CollisionCollection", "CollisionSensor", "CollisionSpace", "Contact",
                           "DoubleAxisHingeJoint", "MotorJoint", "RigidBody",
                           "RigidBodyCollection", "SingleAxisHingeJoint", "SliderJoint",
                           "UniversalJoint"),
    "Picking": ("LinePickSensor", "PickableGroup", "PointPickSensor", "PrimitivePickSensor",
                "VolumePickSensor"),
    "Followers": ("ColorChaser", "ColorDamper", "CoordinateChaser", "CoordinateDamper",
                  "OrientationChaser", "OrientationDamper", "PositionChaser",
                  "PositionChaser2D", "PositionDamper", "PositionDamper2D", "ScalarChaser",
                  "ScalarDamper", "TexCoordChaser2D", "TexCoordDamper2D"),
    "Particle systems": ("BoundedPhysicsModel", "ConeEmitter", "ExplosionEmitter",
                         "ForcePhysicsModel", "ParticleSystem", "PointEmitter",
                         "PolylineEmitter", "SurfaceEmitter", "VolumeEmitter",
                         "WindPhysicsModel"),
    "Volume rendering": ("BlendedVolumeStyle", "BoundaryEnhancementVolumeStyle",
                         "CartoonVolumeStyle", "ComposedVolumeStyle",
                         "EdgeEnhancementVolumeStyle", "IsoSurfaceVolumeData",
                         "OpacityMapVolumeStyle", "ProjectionVolumeStyle",
                         "SegmentedVolumeData", "ShadedVolumeStyle",
                         "SilhouetteEnhancementVolumeStyle", "ToneMappedVolumeStyle",
                         "VolumeData"),
    "Texture projection": ("TextureProjector", "TextureProjectorParallel"),
}
COMPONENT = {name: comp for comp, names in X3D4_NODES.items() for name in names}

#: Roles that make a node "accepted and ignored" when they are all it has.
IGNORED_ROLES = frozenset({"sensor"})
#: Informational nodes: nothing in them can change a pixel.
INFORMATION = frozenset({"WorldInfo"})

RENDERED, IGNORED, UNSUPPORTED = "rendered", "accepted and ignored", "unsupported (warns)"


def status(node_type: NodeType) -> str:
    """RENDERED, IGNORED or UNSUPPORTED, from the declaration (module docstring)."""
    if not node_type.supported:
        return UNSUPPORTED
    roles = node_type.roles
    if roles and roles <= IGNORED_ROLES:
        return IGNORED
    if node_type.container_field == "metadata" or node_type.name in INFORMATION:
        return IGNORED
    if "geometry" in roles and "lines" not in roles:
        if node_type.name not in tessellate.BUILDERS:
            return IGNORED
    return RENDERED


def rows():
    """(component, name, status) of every declared node type, by component then name."""
    order = {comp: k for k, comp in enumerate(X3D4_NODES)}
    out = [(COMPONENT.get(name, "other"), name, status(t)) for name, t in REGISTRY.items()]
    return sorted(out, key=lambda r: (order.get(r[0], len(order)), r[1]))


def undeclared():
    """{component: [names]} of X3D 4.0 node types not in the registry."""
    out = {}
    for comp, names in X3D4_NODES.items():
        missing = [n for n in names if n not in REGISTRY]
        if missing:
            out[comp] = missing
    return out


def markdown(declared=True, missing=True) -> str:
    lines = []
    if declared:
        table = rows()
        counts = {s: sum(1 for r in table if r[2] == s) for s in (RENDERED, IGNORED, UNSUPPORTED)}
        lines += ["| component | node | status |", "|---|---|---|"]
        lines += [f"| {comp} | {name} | {st} |" for comp, name, st in table]
        lines += ["", f"{len(table)} node types declared: {counts[RENDERED]} rendered, "
                      f"{counts[IGNORED]} accepted and ignored, {counts[UNSUPPORTED]} "
                      "unsupported (warn)."]
    if missing:
        gone = undeclared()
        total = sum(len(v) for v in gone.values())
        all_x3d = sum(len(v) for v in X3D4_NODES.values())
        if lines:
            lines.append("")
        lines += [f"Not declared ({total} of the {all_x3d} X3D 4.0 node types; a file that "
                  "uses one warns \"unknown node\" and the node is dropped):", ""]
        lines += [f"* {comp}: {', '.join(names)}" for comp, names in gone.items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--declared-only", action="store_true")
    group.add_argument("--undeclared-only", action="store_true")
    args = parser.parse_args(argv)
    print(markdown(declared=not args.undeclared_only, missing=not args.declared_only))
    return 0


if __name__ == "__main__":
    sys.exit(main())
