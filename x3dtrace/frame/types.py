"""The flattened frame: world-space data types, and nothing that builds them.

A :class:`FrameScene` is what :func:`x3dtrace.frame.flatten.flatten` makes of the
scene graph at one instant; the trace and shading stages read it and never change it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from x3dtrace.frame.camera import Camera
from x3dtrace.geometry import tessellate as tess
from x3dtrace.model.nodes import Node


@dataclasses.dataclass(frozen=True)
class Light:
    """One light in world space (X3D-NOTES section 1.4).

    kind : its LightKind's name (:data:`x3dtrace.frame.lights.LIGHT_KINDS`):
        "directional" | "point" | "spot"
    color : (3,) float64; intensity, ambient : float
    location : (3,) world; direction : (3,) unit world
    light_from_world : (4, 4) — dL and radius are measured in the light's frame
    """

    kind: str
    color: np.ndarray
    intensity: float
    ambient: float
    location: np.ndarray
    direction: np.ndarray
    attenuation: np.ndarray
    radius: float
    beam_width: float
    cutoff: float
    light_from_world: np.ndarray
    shadows: bool
    label: str
    shadow_intensity: float = 1.0


#: Texture slots of a shape (X3D 4 Material fields; Appearance.texture is the
#: diffuse one).  Materials.texture holds a texture index per slot, −1 for none.
SLOTS = ("diffuse", "emissive", "specular", "shininess", "ambient", "occlusion",
         "metallicRoughness")


#: TextureCoordinateGenerator modes computed per hit from the camera (Materials.texgen
#: holds the index; 0: none).  COORD is computed at tessellation instead.
TEXGEN_MODES = ("", "SPHERE", "CAMERASPACENORMAL", "CAMERASPACEPOSITION",
                "CAMERASPACEREFLECTIONVECTOR", "COORD-EYE")


@dataclasses.dataclass(frozen=True)
class Materials:
    """Per-shape material values, each (n_shapes, …) float64, int64 or bool.

    For unlit shapes ``diffuse`` holds the unlit colour (white, or
    UnlitMaterial.emissiveColor); ``lit`` says which equation applies.
    texture : (n, len(SLOTS)) int64 texture index per slot, −1 for none
    rgba : the shape's Color node is a ColorRGBA (its alpha counts)
    translucent : the shape may have alpha < 1 somewhere (transparency,
        ColorRGBA or a texture with alpha): rays continue through it
    physical : PhysicalMaterial (glTF metallic-roughness, :mod:`x3dtrace.shading.equation`);
        its ``diffuse`` is baseColor, and ``metallic``, ``roughness`` apply
    texgen : index into :data:`TEXGEN_MODES` (texture coordinates from the camera)
    has_back, back_* : the terms back faces use instead (Appearance.backMaterial,
        TwoSidedMaterial with separateBackColor); the front values otherwise
    """

    diffuse: np.ndarray
    specular: np.ndarray
    emissive: np.ndarray
    ambient: np.ndarray
    shininess: np.ndarray
    transparency: np.ndarray
    lit: np.ndarray
    solid: np.ndarray
    has_color: np.ndarray
    texture: np.ndarray
    occlusion_strength: np.ndarray
    rgba: np.ndarray
    translucent: np.ndarray
    cast_shadow: np.ndarray
    physical: np.ndarray
    metallic: np.ndarray
    roughness: np.ndarray
    texgen: np.ndarray
    has_back: np.ndarray
    back_diffuse: np.ndarray
    back_specular: np.ndarray
    back_emissive: np.ndarray
    back_ambient: np.ndarray
    back_shininess: np.ndarray
    back_transparency: np.ndarray


@dataclasses.dataclass(frozen=True)
class Fog:
    """The bound Fog (X3D-NOTES 1.1): f0 from the distance dV in the fog's frame."""

    color: np.ndarray
    exponential: bool
    visibility_range: float
    fog_from_world: np.ndarray      # (4, 4)


@dataclasses.dataclass(frozen=True)
class WorldMesh:
    """All triangles of the frame in world space.

    positions : (nv, 3) float64; triangles : (nt, 3) int64 (ccw = front)
    normals : (nt, 3, 3) float64 unit corner normals
    colors : (nt, 3, 4) float64 or None (only rows of shapes with a Color node are used)
    texcoords : (nt, 3, 2) float64 or None
    tri_shape : (nt,) int64 shape index of each triangle
    """

    positions: np.ndarray
    triangles: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None
    texcoords: np.ndarray | None
    tri_shape: np.ndarray

    @property
    def n_triangles(self) -> int:
        return int(len(self.triangles))


@dataclasses.dataclass(frozen=True)
class ShapeInstance:
    """One occurrence of a Shape (a USEd Shape occurs once per path)."""

    shape: Node
    geometry: Node
    world_from_local: np.ndarray
    path: tuple[str, ...]
    scoped_lights: tuple[int, ...]
    segments: int = 0
    n_triangles: int = 0
    clip_planes: tuple[int, ...] = ()     # indices into FrameScene.clip_planes
    local_fog: int = -1                   # index into FrameScene.local_fogs, −1: none


#: The panorama faces of a Background, in the order :attr:`Background.faces` keeps
#: them: the cube faces at −Z, +Z, −X, +X, +Y, −Y of the Background's frame.
PANORAMA_FACES = ("front", "back", "left", "right", "top", "bottom")


@dataclasses.dataclass(frozen=True)
class Background:
    """Sky and ground gradients (X3D-NOTES section 4) and the panorama cube, in world
    space.  ``faces`` holds a Texture or None per :data:`PANORAMA_FACES` entry (empty:
    no panorama); ``pixel_angle`` is the angle one pixel spans at the image centre
    (radians; 0 for an orthographic view), which sizes the panorama's filter."""

    sky_angle: np.ndarray
    sky_color: np.ndarray
    ground_angle: np.ndarray
    ground_color: np.ndarray
    world_from_background: np.ndarray   # (3, 3) rotation
    faces: tuple = ()
    pixel_angle: float = 0.0

    @property
    def uniform(self) -> bool:
        """One colour in every direction (the renderer fills instead of computing)."""
        return len(self.sky_color) == 1 and len(self.ground_color) == 0 and not self.faces


@dataclasses.dataclass(frozen=True)
class FrameScene:
    mesh: WorldMesh
    materials: Materials
    shapes: tuple[ShapeInstance, ...]
    lights: tuple[Light, ...]
    light_scope: np.ndarray            # (n_shapes, n_lights) bool
    camera: Camera
    background: Background
    time: float
    textures: tuple = ()
    fog: Fog | None = None
    texture_mode: str = "modulate"
    lines: object = None          # overlay.WorldLines: line and point geometry
    texture_filter: str = "trilinear"
    #: ClipPlanes: (k, 4) float64 world planes (unit normals; kept where n·p + d ≥ 0)
    #: and which shapes each clips, (n_shapes, k) bool.
    clip_planes: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))
    shape_clip: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0), bool))
    #: LocalFogs (Fog, or None for one with visibilityRange 0) and the one fogging each
    #: shape, (n_shapes,) int64, −1: the bound Fog.
    local_fogs: tuple = ()
    shape_fog: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))


#: Default silhouette error target of the adaptive tessellation, in pixels.  The
#: issue asks for 0.5; 0.1 also meets "at most half the triangles of the smallest
#: fixed level with the same silhouette mismatch" (tests/reference/
#: test_adaptive_tessellation.py: 0.5 px gave 75 % of it, 0.1 px gives 40–46 %).
DEFAULT_TOLERANCE_PX = tess.DEFAULT_TOLERANCE_PX


@dataclasses.dataclass(frozen=True)
class FlattenOptions:
    """viewpoint : DEF name or description of the viewpoint to bind (None: the first)
    tessellation : fixed segments for curved primitives (None: from the screen size)
    tolerance_px : silhouette error target for the adaptive choice
    straighten_horizon : remove the viewpoint's roll, as X_ITE does by default
    flat_normals : shade every triangle with its face normal (for speed/accuracy studies)
    resource_roots : folders texture URLs may read from (the scene's, and --allow-outside)
    texture_mode : "modulate" (X3D 4: texture × colour) or "replace" (X3D 3 tables)
    texture_filter : "trilinear" or "xite" (:mod:`x3dtrace.textures.texture`)
    shadows : "x3d" (lights with shadows TRUE), "all" or "none"
    camera : None, or an :class:`x3dtrace.options.CameraOverride` (read by its
        attributes ``position``, ``orientation``, ``look_at``, ``fov``: this stage does
        not import the options layer above it)
    viewpoint : also an index from 0 into the viewpoints (``viewpoint_list``)
    """

    viewpoint: str | int | None = None
    tessellation: int | None = None
    tolerance_px: float = DEFAULT_TOLERANCE_PX
    max_triangles: int = 50_000_000
    straighten_horizon: bool = False
    flat_normals: bool = False
    resource_roots: tuple = ()
    texture_mode: str = "modulate"
    texture_filter: str = "trilinear"
    shadows: str = "x3d"
    camera: object = None


@dataclasses.dataclass(frozen=True)
class WorldLines:
    """All line and point geometry of a frame in world space.

    segments : (n, 2, 3) float64; segment_colors : (n, 2, 3) float64
    points : (m, 3) float64; point_colors : (m, 3) float64
    segment_widths : (n,) float64, point_sizes : (m,) float64 in pixels
    """

    segments: np.ndarray
    segment_colors: np.ndarray
    points: np.ndarray
    point_colors: np.ndarray
    segment_widths: np.ndarray
    point_sizes: np.ndarray

    @staticmethod
    def empty() -> "WorldLines":
        return WorldLines(np.zeros((0, 2, 3)), np.zeros((0, 2, 3)), np.zeros((0, 3)),
                          np.zeros((0, 3)), np.zeros(0), np.zeros(0))

    @property
    def is_empty(self) -> bool:
        return len(self.segments) == 0 and len(self.points) == 0
