"""Flatten a scene at one instant into world-space arrays: a :class:`FrameScene`.

Input: the loaded :class:`~x3dtrace.model.nodes.SceneGraph` and the instant's
:class:`~x3dtrace.animation.values.FieldValues`.  Output: every visible shape's
triangles in world space (one concatenated mesh), per-shape materials, the
lights with their scopes, the bound camera and background.  Transforms apply
here and only here: points by the model matrix, normals by the normal matrix
(:func:`x3dtrace.model.transforms.normal_matrix`), winding flipped where det < 0.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np

from x3dtrace.animation.values import FieldValues
from x3dtrace.frame.appearance import TextureTable, appearance_row, texgen_mode, texture_transform
from x3dtrace.frame.camera import Camera, ViewpointInfo, axis_angle, override_pose, validate_fov
from x3dtrace.frame.lights import headlight as _headlight
from x3dtrace.frame.lights import light_from_node
from x3dtrace.frame.shapes import (
    TessellationCache,
    flat_mesh,
    join_lines,
    segments_for,
    world_lines,
    world_mesh,
)
from x3dtrace.frame.types import (
    PANORAMA_FACES,
    SLOTS,
    Background,
    FlattenOptions,
    Fog,
    FrameScene,
    Materials,
    ShapeInstance,
)
from x3dtrace.geometry import tessellate as tess
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import X3DError, warn
from x3dtrace.model.nodes import Node, SceneGraph


# -- traversal -----------------------------------------------------------------------------
@dataclasses.dataclass
class _Collect:
    values: FieldValues
    shapes: list = dataclasses.field(default_factory=list)
    lights: list = dataclasses.field(default_factory=list)
    viewpoints: list = dataclasses.field(default_factory=list)
    navigation: list = dataclasses.field(default_factory=list)
    backgrounds: list = dataclasses.field(default_factory=list)
    fogs: list = dataclasses.field(default_factory=list)
    warned: set = dataclasses.field(default_factory=set)
    viewer: Camera | None = None     # for LOD and Billboard; None in the first pass
    view_dependent: bool = False     # the scene has LOD or Billboard nodes
    clip_planes: list = dataclasses.field(default_factory=list)   # (4,) world planes
    local_fogs: list = dataclasses.field(default_factory=list)    # Fog | None


def _children(node: Node, world: np.ndarray, c: _Collect):
    """A group's frame and the children it draws: Group's rule, all of ``children``."""
    return world, c.values.get(node, "children")


def _billboard(node: Node, world: np.ndarray, c: _Collect):
    c.view_dependent = True
    if c.viewer is not None:
        world = world @ tf.linear(_billboard_rotation(world, c.values.get(node, "axisOfRotation"),
                                                      c.viewer))
    return world, c.values.get(node, "children")


def _humanoid(node: Node, world: np.ndarray, c: _Collect):
    # A humanoid draws its skeleton and its skin; joints, segments and sites are
    # lists of nodes inside the skeleton (USE), not drawn again.
    return world, c.values.get(node, "skeleton") + c.values.get(node, "skin")


def _switch(node: Node, world: np.ndarray, c: _Collect):
    children, choice = c.values.get(node, "children"), c.values.get(node, "whichChoice")
    return world, (children[choice],) if 0 <= choice < len(children) else ()


def _lod(node: Node, world: np.ndarray, c: _Collect):
    c.view_dependent = True
    return world, _lod_level(node, c.values.get(node, "children"), world, c)


#: Grouping nodes (role "grouping") that place or choose their children otherwise than
#: Group (:func:`_children`): (node, world, c) → (frame of the children, children drawn).
#: Those with role "transform" (Transform's fields and matrix) are moved first.
_GROUPS = {"Billboard": _billboard, "HAnimHumanoid": _humanoid, "Switch": _switch,
           "LOD": _lod}


def _visit(node: Node, world: np.ndarray, scoped: tuple[int, ...], path: tuple[str, ...],
           c: _Collect, in_inline: bool, clips: tuple[int, ...] = (), fog: int = -1):
    get = lambda f: c.values.get(node, f)  # noqa: E731
    roles = node.type.roles
    if "visible" in node.values and not get("visible"):
        return
    if "shape" in roles:
        geometry = get("geometry")
        if geometry is not None:
            c.shapes.append(ShapeInstance(node, geometry, world, path + (node.label(),), scoped,
                                          clip_planes=clips, local_fog=fog))
        return
    if "viewpoint" in roles and not in_inline:
        c.viewpoints.append((node, world))
        return
    if "navigation" in roles and not in_inline:
        c.navigation.append(node)
        return
    if "background" in roles and not in_inline:
        c.backgrounds.append((node, world))
        return
    if "fog" in roles and not in_inline:
        c.fogs.append((node, world))
        return
    if "grouping" not in roles:
        return
    if "transform" in roles:
        world = world @ tf.transform_matrix(get("translation"), get("rotation"), get("scale"),
                                            get("scaleOrientation"), get("center"))
    world, children = _GROUPS.get(node.type_name, _children)(node, world, c)
    local = _group_lights(children, world, c, scoped)
    clips = clips + _clip_planes(children, world, c)
    fog = _local_fog(children, world, c, fog)
    path = path + (node.label(),)
    inline = in_inline or "inline" in roles
    for child in children:
        _visit(child, world, local, path, c, inline, clips, fog)


def _group_lights(children, world: np.ndarray, c: _Collect,
                  scoped: tuple[int, ...]) -> tuple[int, ...]:
    """Register the lights that are on among a group's ``children`` (in the group's frame
    ``world``); the scope of the group's contents: ``scoped`` plus its non-global lights
    (global ones light everything, others this group only)."""
    local = list(scoped)
    for child in children:
        if "light" in child.type.roles and c.values.get(child, "on"):
            is_global = bool(c.values.get(child, "global"))
            c.lights.append((light_from_node(child, c.values, world), is_global))
            if not is_global:
                local.append(len(c.lights) - 1)
    return tuple(local)


def _local_fog(children, world: np.ndarray, c: _Collect, outer: int) -> int:
    """The LocalFog for this group's geometry (ISO/IEC 19775-1 24.4.3): the first
    enabled one among ``children``, else the enclosing group's (``outer``)."""
    for child in children:
        if child.type_name == "LocalFog" and c.values.get(child, "enabled"):
            c.local_fogs.append(_fog_of(child, world, c.values))
            return len(c.local_fogs) - 1
    return outer


def _clip_planes(children, world: np.ndarray, c: _Collect) -> tuple[int, ...]:
    """Register the enabled ClipPlanes among ``children`` (they clip their group's
    geometry, ISO/IEC 19775-1 11.4.1); their indices into ``c.clip_planes``.

    A plane (a, b, c, d) keeps local points with a·x + b·y + c·z + d ≥ 0; in world
    space it is plane · world⁻¹, scaled to a unit normal.
    """
    found = []
    for child in children:
        if child.type_name != "ClipPlane" or not c.values.get(child, "enabled"):
            continue
        plane = np.asarray(c.values.get(child, "plane"), float)
        try:
            world_plane = plane @ np.linalg.inv(world)
        except np.linalg.LinAlgError:
            continue                                  # a collapsed group: nothing to clip
        norm = np.linalg.norm(world_plane[:3])
        if norm == 0 or not np.isfinite(norm):
            warn("a plane with a zero normal clips nothing; ignored", child.loc,
                 child.label(), "plane")
            continue
        c.clip_planes.append(world_plane / norm)
        found.append(len(c.clip_planes) - 1)
    return tuple(found)


def _lod_level(node: Node, children, world, c: _Collect):
    """The one child an LOD shows: level i where range[i−1] ≤ d < range[i], d the
    viewer's distance to ``center`` (X3D 23.4.2); the first level before the
    viewer is known or when range is empty."""
    if not children:
        return ()
    ranges = np.asarray(c.values.get(node, "range"), float)
    if c.viewer is None or len(ranges) == 0:
        return children[:1]
    center = tf.apply_points(world, np.asarray(c.values.get(node, "center"), float)[None])[0]
    d = float(np.linalg.norm(c.viewer.position - center))
    level = int(np.searchsorted(ranges, d, side="right"))
    return (children[min(level, len(children) - 1)],)


def _billboard_rotation(world, axis, viewer: Camera) -> np.ndarray:
    """(3, 3) rotation turning a Billboard's local +Z toward the viewer (X3D 10.4.1).

    About ``axis`` when it is non-zero; with axis (0, 0, 0) the children are
    screen-aligned (+Z to the viewer, +Y along the viewer's up).
    """
    try:
        local_from_world = np.linalg.inv(world)
    except np.linalg.LinAlgError:
        return np.eye(3)
    to_viewer = tf.apply_points(local_from_world, viewer.position[None])[0]
    axis = np.asarray(axis, float)
    if np.linalg.norm(axis) == 0:
        z = tf.unitize(to_viewer, np.array([0.0, 0.0, 1.0]))
        up = tf.apply_vectors(local_from_world[:3, :3], viewer.basis[:, 1])
        x = np.cross(up, z)
        if np.linalg.norm(x) < 1e-12:
            return np.eye(3)
        x /= np.linalg.norm(x)
        return np.stack([x, np.cross(z, x), z], axis=1)
    a = axis / np.linalg.norm(axis)
    v = to_viewer - (to_viewer @ a) * a              # viewer direction in the axis' plane
    z = np.array([0.0, 0.0, 1.0]) - a[2] * a         # +Z in the same plane
    if np.linalg.norm(v) < 1e-12 or np.linalg.norm(z) < 1e-12:
        return np.eye(3)                             # viewer on the axis: undefined
    v, z = v / np.linalg.norm(v), z / np.linalg.norm(z)
    angle = np.arctan2(np.cross(z, v) @ a, z @ v)
    return tf.rotation_matrix((*a, angle))


def _root_group(graph: SceneGraph, c: _Collect):
    """The Scene behaves as a group: its lights scope over all its roots."""
    local = _group_lights(graph.roots, tf.IDENTITY, c, ())
    clips = _clip_planes(graph.roots, tf.IDENTITY, c)
    fog = _local_fog(graph.roots, tf.IDENTITY, c, -1)
    for node in graph.roots:
        _visit(node, tf.IDENTITY, local, (), c, False, clips, fog)


# -- camera, background ------------------------------------------------------------------
def _viewpoint_index(want) -> int | None:
    """``want`` as an index into the viewpoint list: an int, or a string of digits."""
    if isinstance(want, bool):
        return None
    if isinstance(want, int):
        return want
    text = str(want).strip()
    return int(text) if text.isdigit() else None


def _viewpoint_names(c: _Collect) -> str:
    """The viewpoints for an error message: ``0 'front', 1 'Top view', 2 (no name)``."""
    names = []
    for index, (node, _) in enumerate(c.viewpoints):
        name = node.def_name or c.values.get(node, "description")
        names.append(f"{index} {name!r}" if name else f"{index} (no DEF or description)")
    return ", ".join(names) or "none"


def _choose_viewpoint(c: _Collect, want, graph: SceneGraph):
    """(node, world) of the viewpoint ``want`` names: a DEF name or description first
    (so a description "2" is found as such), else an index from 0 into the viewpoints
    in traversal order (:func:`viewpoint_list`); (None, identity) for no viewpoint
    without ``want``."""
    if want is None:
        return c.viewpoints[0] if c.viewpoints else (None, tf.IDENTITY)
    if isinstance(want, str):
        for node, w in c.viewpoints:
            if want in (node.def_name, c.values.get(node, "description")):
                return node, w
    index = _viewpoint_index(want)
    if index is not None and 0 <= index < len(c.viewpoints):
        return c.viewpoints[index]
    what = f"no viewpoint {index}" if index is not None else f"no viewpoint named {want!r}"
    raise X3DError(f"{what} (have: {_viewpoint_names(c)})", None, graph.path)


def _camera(c: _Collect, options: FlattenOptions, graph: SceneGraph) -> tuple[Camera, bool]:
    vp, world = _choose_viewpoint(c, options.viewpoint, graph)
    nav = c.navigation[0] if c.navigation else None
    headlight = True if nav is None else bool(c.values.get(nav, "headlight"))
    near, far = 0.125, math.inf
    if nav is not None:
        avatar = c.values.get(nav, "avatarSize")
        if len(avatar) and avatar[0] > 0:
            near = float(avatar[0]) / 2
        limit = float(c.values.get(nav, "visibilityLimit"))
        if limit > 0:
            far = limit
    position, orientation, fov, ortho = np.array([0.0, 0.0, 10.0]), (0, 0, 1, 0), math.pi / 4, None
    if vp is not None:
        get = lambda f: c.values.get(vp, f)  # noqa: E731
        position = np.asarray(get("position"), float)
        orientation = get("orientation")
        if vp.type_name == "OrthoViewpoint":
            ortho = np.asarray(get("fieldOfView"), float)
            if len(ortho) != 4 or ortho[2] <= ortho[0] or ortho[3] <= ortho[1]:
                raise X3DError("fieldOfView must be minX minY maxX maxY with max > min", vp.loc,
                               vp.label(), "fieldOfView")
        else:
            fov = validate_fov(float(get("fieldOfView")), vp.loc, vp.label())
        if get("nearDistance") > 0:
            near = float(get("nearDistance"))
        if get("farDistance") > 0:
            far = float(get("farDistance"))
    world_from_view = world @ tf.translation_matrix(position) @ tf.linear(
        tf.rotation_matrix(orientation))
    basis = world_from_view[:3, :3]
    norms = np.linalg.norm(basis, axis=0)
    if np.any(norms == 0) or not np.all(np.isfinite(basis)):
        raise X3DError("the viewpoint's transform is singular", vp.loc if vp else None,
                       vp.label() if vp else None)
    basis = basis / norms
    eye = world_from_view[:3, 3].copy()
    override = options.camera
    if override is not None:
        if override.fov is not None:
            if ortho is not None:
                raise X3DError("--fov is an angle, and this OrthoViewpoint's view is an extent "
                               "(fieldOfView minX minY maxX maxY): leave --fov out or choose "
                               "a perspective Viewpoint", vp.loc, vp.label(), "fieldOfView")
            fov = override.fov
        eye, basis = override_pose(eye, basis, override, vp.label() if vp else None)
    # avatarSize, visibilityLimit and near/farDistance are in the viewpoint's
    # coordinate system (X3D 23.4.4): scale them by its transformation.
    scale = float(np.cbrt(abs(np.prod(norms))))
    near, far = near * scale, far * scale
    if ortho is not None:
        ortho = ortho * scale
    camera = Camera(eye, basis, fov, ortho, near, far)
    return (camera.straightened() if options.straighten_horizon else camera), headlight


def _background(c: _Collect, table: TextureTable, camera: Camera, size) -> Background:
    if not c.backgrounds:
        zero = np.zeros(0)
        return Background(zero, np.zeros((1, 3)), zero, np.zeros((0, 3)), np.eye(3))
    node, world = c.backgrounds[0]
    faces = _panorama(node, c.values, table)
    pixel_angle = 0.0 if camera.ortho is not None else \
        2.0 * camera.half_extents(*size)[1] / size[1]
    get = lambda f: np.asarray(c.values.get(node, f), float)  # noqa: E731
    sky_color, sky_angle = get("skyColor").reshape(-1, 3), get("skyAngle")
    ground_color, ground_angle = get("groundColor").reshape(-1, 3), get("groundAngle")
    if len(sky_color) == 0:
        sky_color = np.zeros((1, 3))
    for colors, angles, what in ((sky_color, sky_angle, "sky"),
                                 (ground_color, ground_angle, "ground")):
        if len(colors) and len(colors) != len(angles) + 1:
            raise X3DError(f"{what}Color needs one more value than {what}Angle "
                           f"({len(colors)} colours, {len(angles)} angles)", node.loc,
                           node.label(), f"{what}Color")
        if np.any(np.diff(angles) < 0):
            raise X3DError(f"{what}Angle must increase", node.loc, node.label(), f"{what}Angle")
    rotation = world[:3, :3] / np.maximum(np.linalg.norm(world[:3, :3], axis=0), 1e-300)
    return Background(sky_angle, sky_color, ground_angle, ground_color, rotation, faces,
                      pixel_angle)


def _panorama(node: Node, values: FieldValues, table: TextureTable) -> tuple:
    """The six panorama textures of a Background (``frontUrl``…) or TextureBackground
    (``frontTexture``…) in :data:`PANORAMA_FACES` order; () when it has none."""
    if node.type_name == "TextureBackground":
        faces = tuple(None if values.get(node, f"{face}Texture") is None
                      else table.texture(values.get(node, f"{face}Texture"))
                      for face in PANORAMA_FACES)
    else:
        faces = tuple(table.image(values.get(node, f"{face}Url"), node, False, False,
                                  f"{face}Url") if values.get(node, f"{face}Url") else None
                      for face in PANORAMA_FACES)
    return faces if any(face is not None for face in faces) else ()


def _fog(c: _Collect) -> Fog | None:
    """The bound Fog (the first in the main file), or None."""
    if not c.fogs:
        return None
    node, world = c.fogs[0]
    return _fog_of(node, world, c.values)


def _fog_of(node: Node, world: np.ndarray, values: FieldValues) -> Fog | None:
    """A Fog or LocalFog node as :class:`Fog` (None: visibilityRange 0, no fog)."""
    get = lambda f: values.get(node, f)  # noqa: E731
    visibility = float(get("visibilityRange"))
    if visibility < 0:
        raise X3DError(f"must be ≥ 0, got {visibility:g}", node.loc, node.label(),
                       "visibilityRange")
    if visibility == 0:
        return None                          # 0 disables fog
    kind = str(get("fogType")).upper()
    if kind not in ("LINEAR", "EXPONENTIAL"):
        warn(f"unknown fogType {kind!r}; LINEAR used", node.loc, node.label(), "fogType")
    try:
        fog_from_world = np.linalg.inv(world)
    except np.linalg.LinAlgError:
        fog_from_world = np.linalg.pinv(world)
    return Fog(np.asarray(get("color"), float), kind == "EXPONENTIAL", visibility, fog_from_world)


def viewpoint_list(graph: SceneGraph, values: FieldValues) -> list[ViewpointInfo]:
    """Every bindable Viewpoint and OrthoViewpoint of ``graph`` at ``values.time``, in the
    order (and so with the indices) :func:`flatten` chooses from: traversal order of
    the main file (not Inlines), skipping what is not drawn (an invisible group, a
    Switch's other children, an LOD's other levels); a USEd viewpoint once per place."""
    c = _Collect(values)
    _root_group(graph, c)
    infos = []
    for index, (node, world) in enumerate(c.viewpoints):
        get = functools.partial(values.get, node)
        fov = get("fieldOfView")
        fov = float(fov) if node.type_name == "Viewpoint" else tuple(float(v) for v in fov)
        world_from_view = world @ tf.translation_matrix(get("position")) @ tf.linear(
            tf.rotation_matrix(get("orientation")))
        basis = world_from_view[:3, :3]
        norms = np.linalg.norm(basis, axis=0)
        world_orientation = axis_angle(basis / np.where(norms > 0, norms, 1.0))
        infos.append(ViewpointInfo(
            index, node.type_name, node.def_name or "", str(get("description")),
            tuple(float(v) for v in get("position")),
            tuple(float(v) for v in get("orientation")), fov,
            tuple(float(v) for v in world_from_view[:3, 3]), world_orientation, index == 0,
            node.loc.path if node.loc else graph.path, node.loc.line if node.loc else 0))
    return infos


def flatten(graph: SceneGraph, values: FieldValues, size: tuple[int, int],
            options: FlattenOptions = FlattenOptions(),
            cache: TessellationCache | None = None, texture_cache=None) -> FrameScene:
    """The world-space :class:`FrameScene` of ``graph`` at ``values.time``.

    size : (width, height) of the image, used to choose tessellation.
    cache, texture_cache : reused across frames (see :class:`TessellationCache`).
    """
    from x3dtrace.textures.texture import TextureCache

    cache = cache if cache is not None else TessellationCache()
    roots = options.resource_roots or (str(Path(graph.path).resolve().parent),)
    table = TextureTable(texture_cache if texture_cache is not None else TextureCache(),
                          roots, values)
    c = _Collect(values)
    _root_group(graph, c)
    camera, headlight = _camera(c, options, graph)
    if c.view_dependent:
        # LOD and Billboard depend on where the viewer is: traverse again knowing it.
        c = _Collect(values, viewer=camera)
        _root_group(graph, c)
    lights = [light for light, _ in c.lights]
    if options.shadows == "all":
        lights = [dataclasses.replace(light, shadows=True) for light in lights]
    elif options.shadows == "none":
        lights = [dataclasses.replace(light, shadows=False) for light in lights]
    is_global = [g for _, g in c.lights]
    if headlight:
        # X3D-NOTES 1.4: a global DirectionalLight along the view direction (no shadows).
        lights.append(_headlight(camera.forward))
        is_global.append(True)

    instances, local_meshes, rows, uv_matrices = [], [], [], []
    line_parts = []
    total = 0
    for inst in c.shapes:
        geometry = inst.geometry
        if "lines" in geometry.type.roles:
            line_parts.append(world_lines(inst, values, camera))
            continue
        if "geometry" not in geometry.type.roles:
            key = ("geometry", geometry.type_name)
            if key not in c.warned:
                c.warned.add(key)
                warn(f"{geometry.type_name} is not a geometry node; shape skipped", geometry.loc,
                     geometry.label())
            continue
        segments = segments_for(inst, values, camera, size, options) \
            if geometry.type_name in tess.CURVED else 0
        mesh = cache.get(geometry, values, segments)
        if mesh is None:
            continue
        total += mesh.n_triangles
        if total > options.max_triangles:
            raise X3DError(f"the scene has more than {options.max_triangles} triangles "
                           "(limit max_triangles)", geometry.loc, geometry.label())
        instances.append(dataclasses.replace(inst, segments=segments,
                                             n_triangles=mesh.n_triangles))
        local_meshes.append(mesh)
        row = appearance_row(inst.shape, values, table)
        color_node = values.get(geometry, "color") if "color" in geometry.values else None
        rgba = color_node is not None and color_node.type_name == "ColorRGBA"
        alpha_texture = any(table.textures[t].has_alpha for t in row["texture"][:1] if t >= 0)
        row.update(texgen=texgen_mode(geometry, values))
        row.update(solid=mesh.solid, has_color=mesh.colors is not None, rgba=rgba,
                   translucent=max(row["transparency"], row["back_transparency"]) > 0
                   or rgba or alpha_texture,
                   cast_shadow=bool(values.get(inst.shape, "castShadow")))
        rows.append(row)
        uv_matrices.append(texture_transform(inst.shape, values))
    n = len(instances)

    def column(name, dtype, width=None):
        data = np.array([r[name] for r in rows], dtype)
        return data.reshape((n, width) if width else (n,))

    materials = Materials(
        column("diffuse", float, 3), column("specular", float, 3), column("emissive", float, 3),
        column("ambient", float), column("shininess", float), column("transparency", float),
        column("lit", bool), column("solid", bool), column("has_color", bool),
        column("texture", np.int64, len(SLOTS)), column("occlusion_strength", float),
        column("rgba", bool), column("translucent", bool), column("cast_shadow", bool),
        column("physical", bool), column("metallic", float), column("roughness", float),
        column("texgen", np.int64), column("has_back", bool), column("back_diffuse", float, 3),
        column("back_specular", float, 3), column("back_emissive", float, 3),
        column("back_ambient", float), column("back_shininess", float),
        column("back_transparency", float))
    scope = np.zeros((n, len(lights)), bool)
    scope[:, np.array(is_global, bool)] = True
    for index, inst in enumerate(instances):
        scope[index, list(inst.scoped_lights)] = True
    if options.flat_normals:
        local_meshes = [flat_mesh(m) for m in local_meshes]
        world = world_mesh(instances, local_meshes, n, uv_matrices)
    else:
        world = cache.world_mesh(instances, local_meshes, uv_matrices,
                                 lambda: world_mesh(instances, local_meshes, n, uv_matrices))
    background = _background(c, table, camera, size)
    clip_planes = np.array(c.clip_planes, float).reshape(-1, 4)
    shape_clip = np.zeros((n, len(clip_planes)), bool)
    for index, inst in enumerate(instances):
        shape_clip[index, list(inst.clip_planes)] = True
    shape_fog = np.array([inst.local_fog for inst in instances], np.int64).reshape(n)
    return FrameScene(world, materials, tuple(instances), tuple(lights), scope, camera,
                      background, values.time, tuple(table.textures), _fog(c),
                      options.texture_mode, join_lines(line_parts),
                      options.texture_filter, clip_planes, shape_clip, tuple(c.local_fogs),
                      shape_fog)
