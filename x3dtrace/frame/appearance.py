"""Appearance at one instant: material terms, texture slots and the texture table
of a frame (X3D-NOTES 1.3; clause 12 and 18 of the standard)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from x3dtrace.animation.values import FieldValues
from x3dtrace.frame.types import PANORAMA_FACES, SLOTS, TEXGEN_MODES
from x3dtrace.geometry import tessellate as tess
from x3dtrace.model.errors import warn
from x3dtrace.model.nodes import Node, SceneGraph
from x3dtrace.model.urls import FileRead, quiet

# -- materials ----------------------------------------------------------------------------
_WHITE = np.ones(3)


class TextureTable:
    """Textures of a frame, one entry per texture node, loaded through the cache."""

    def __init__(self, cache, roots, values):
        self.cache, self.roots, self.values = cache, roots, values
        self.textures, self.index = [], {}

    def add(self, node: Node | None) -> int:
        """The index of ``node``'s texture in :attr:`textures`, or −1 for none."""
        if node is None:
            return -1
        if node.serial in self.index:
            return self.index[node.serial]
        texture = self.texture(node)
        if texture is None:
            return -1
        self.index[node.serial] = len(self.textures)
        self.textures.append(texture)
        return self.index[node.serial]

    def texture(self, node: Node):
        """The :class:`~x3dtrace.textures.texture.Texture` of a texture node, or None."""
        from x3dtrace.textures import texture as tx
        get = lambda f: self.values.get(node, f)  # noqa: E731
        name = node.type_name
        if name == "MultiTexture":
            # The first stage only (X3D 18.4.3's other stages and modes are not drawn).
            stages = get("texture")
            if len(stages) > 1:
                warn(f"only the first of {len(stages)} MultiTexture stages is drawn",
                     node.loc, node.label(), "texture")
            return self.texture(stages[0]) if stages else None
        repeat_s, repeat_t = self._repeat(node)
        if name == "ImageTexture":
            # URLs resolve against the file the node is in (a string scene: its base_dir).
            return self.image(get("url"), node, repeat_s, repeat_t)
        if name == "MovieTexture":
            path = self.resolve(get("url"), node)
            timing = {k: get(f) for k, f in (
                ("loop", "loop"), ("speed", "speed"), ("start_time", "startTime"),
                ("stop_time", "stopTime"), ("pause_time", "pauseTime"),
                ("resume_time", "resumeTime"))}
            return self.cache.movie_texture(path, timing, self.values.time, repeat_s, repeat_t,
                                            node.loc, node.label())
        if name == "PixelTexture":
            image = tx.pixel_texture_image(get("image"))
            # An empty PixelTexture: as if there were no texture.
            return (tx.Texture.from_array(image, repeat_s, repeat_t, node.label())
                    if image.size else None)
        warn(f"{name} is not rendered; the shape is drawn untextured", node.loc, node.label())
        return None

    def _repeat(self, node: Node) -> tuple[bool, bool]:
        """Wrap (True) or clamp in s and t: repeatS/repeatT, or the TextureProperties'
        boundary modes when there is one (REPEAT wraps; CLAMP, CLAMP_TO_EDGE,
        CLAMP_TO_BOUNDARY and MIRRORED_REPEAT, which x3dtrace does not mirror, clamp)."""
        props = self.values.get(node, "textureProperties")
        if props is None:
            return bool(self.values.get(node, "repeatS")), bool(self.values.get(node, "repeatT"))
        clamping = ("CLAMP", "CLAMP_TO_EDGE", "CLAMP_TO_BOUNDARY", "MIRRORED_REPEAT")
        wrap = []
        for field in ("boundaryModeS", "boundaryModeT"):
            mode = str(self.values.get(props, field)).upper()
            if mode == "MIRRORED_REPEAT":
                warn("MIRRORED_REPEAT is drawn clamped", props.loc, props.label(), field)
            elif mode != "REPEAT" and mode not in clamping:
                warn(f"unknown boundary mode {mode!r}; REPEAT is used", props.loc,
                     props.label(), field)
            wrap.append(mode not in clamping)
        return wrap[0], wrap[1]

    def resolve(self, urls, node: Node, field: str = "url") -> Path | None:
        """The local file of ``urls`` (an MFString of ``node``), resolved against the
        file ``node`` is in (a string scene: its base_dir), or None (warned)."""
        read = _resolve(urls, node, self.roots, field)
        return None if read is None else read.path

    def image(self, urls, node: Node, repeat_s: bool, repeat_t: bool, field: str = "url"):
        """The image texture of ``urls`` (an MFString of ``node``); a magenta checker if
        none can be read."""
        return self.cache.image_texture(self.resolve(urls, node, field), repeat_s, repeat_t,
                                        node.loc, node.label())


def _resolve(urls, node: Node, roots, field: str = "url", report=warn) -> FileRead | None:
    """``urls`` of ``node`` resolved as rendering resolves them: against the folder of the
    file ``node`` is in (a string scene: ``roots[0]``), under ``roots``."""
    from x3dtrace.textures import texture as tx
    base = Path(roots[0]) if node.loc.path == "<string>" else Path(node.loc.path).parent
    return tx.resolve_texture(urls, base, roots, node.loc, node.label(), field, report)


#: The URL fields rendering reads files from, by node type: textures and the
#: Background panorama (TextureBackground's faces are texture nodes).
URL_FIELDS = {"ImageTexture": ("url",), "MovieTexture": ("url",),
              "Background": tuple(f"{face}Url" for face in PANORAMA_FACES)}


def texture_files(graph: SceneGraph, roots) -> list[FileRead]:
    """The files rendering ``graph`` reads for textures and panoramas, resolved now.

    Every node of :data:`URL_FIELDS` in ``graph.walk()`` (bound or not, shown or not:
    what any frame may read), each field at its loaded value, resolved quietly by the
    function and rules rendering uses, with the same ``roots`` (the render option
    ``resource_roots``).  A URL a ROUTE or Script changes is resolved when a frame
    needs it (:meth:`x3dtrace.textures.texture.TextureCache.files` records it then).
    Returns one FileRead per node field that names a file, in walk order.
    """
    roots = tuple(roots) or (str(Path(graph.path).resolve().parent),)
    out = []
    for node in graph.walk():
        for field in URL_FIELDS.get(node.type_name, ()):
            read = _resolve(node[field], node, roots, field, quiet)
            if read is not None:
                out.append(read)
    return out


def texgen_mode(geometry: Node, values: FieldValues) -> int:
    """The :data:`TEXGEN_MODES` index of a geometry's TextureCoordinateGenerator."""
    node = tess.texcoord_node(geometry, values)
    if node is None or node.type_name != "TextureCoordinateGenerator":
        return 0
    mode = str(values.get(node, "mode")).upper()
    if mode in TEXGEN_MODES[1:]:
        return TEXGEN_MODES.index(mode)
    if mode not in ("COORD", "BOUNDS"):
        warn(f"TextureCoordinateGenerator mode {mode!r} is not drawn; the default texture "
             "mapping is used", node.loc, node.label(), "mode")
    return 0


def _unit_fields(node: Node, values: FieldValues, names) -> dict:
    """Fields whose range is [0, 1], clamped into it with a warning (as browsers do:
    real files carry e.g. VRML 1's shininess 50)."""
    out = {}
    for name in names:
        value = float(values.get(node, name))
        if not 0.0 <= value <= 1.0:
            warn(f"must be in [0, 1], got {value:g}; {min(max(value, 0.0), 1.0):g} is used",
                 node.loc, node.label(), name)
        out[name] = min(max(value, 0.0), 1.0)
    return out


def appearance_row(shape: Node, values: FieldValues, table: TextureTable) -> dict:
    """Material values of a Shape, per X3D-NOTES 1.2 and 1.3."""
    appearance = values.get(shape, "appearance")
    material = values.get(appearance, "material") if appearance is not None else None
    texture = values.get(appearance, "texture") if appearance is not None else None
    slots = [-1] * len(SLOTS)
    row = dict(diffuse=_WHITE, specular=np.zeros(3), emissive=np.zeros(3), ambient=0.0,
               shininess=0.0, transparency=0.0, lit=False, occlusion_strength=1.0,
               physical=False, metallic=0.0, roughness=0.0)
    if material is not None:
        get = lambda f: values.get(material, f)  # noqa: E731
        kind = material.type_name
        if kind == "UnlitMaterial":
            row.update(diffuse=np.asarray(get("emissiveColor"), float),
                       transparency=float(get("transparency")))
            slots[0] = table.add(get("emissiveTexture"))
        elif kind == "Material":
            row.update(_phong(material, values, ""), lit=True,
                       occlusion_strength=float(get("occlusionStrength")))
            for k, slot in enumerate(SLOTS):
                if slot != "metallicRoughness":            # PhysicalMaterial's only
                    slots[k] = table.add(get(f"{slot}Texture"))
        elif kind == "PhysicalMaterial":
            unit = _unit_fields(material, values, ("metallic", "roughness", "transparency",
                                                   "occlusionStrength"))
            row.update(diffuse=np.asarray(get("baseColor"), float),
                       emissive=np.asarray(get("emissiveColor"), float),
                       transparency=unit["transparency"], lit=True, physical=True,
                       metallic=unit["metallic"], roughness=unit["roughness"],
                       occlusion_strength=unit["occlusionStrength"])
            for slot, field in (("diffuse", "baseTexture"), ("emissive", "emissiveTexture"),
                                ("occlusion", "occlusionTexture"),
                                ("metallicRoughness", "metallicRoughnessTexture")):
                slots[SLOTS.index(slot)] = table.add(get(field))
        elif kind == "TwoSidedMaterial":
            row.update(_phong(material, values, ""), lit=True)
            if get("separateBackColor"):
                row.update(_back(_phong(material, values, "back")))
    if material is not None and material.type_name == "Material" and appearance is not None:
        back = values.get(appearance, "backMaterial")
        if back is not None and back.type_name == "Material":
            row.update(_back(_phong(back, values, "")))
        elif back is not None:
            warn(f"a {back.type_name} backMaterial is not drawn (only a Material, like the "
                 "front one)", back.loc, back.label())
    for name in ("diffuse", "specular", "emissive", "ambient", "shininess", "transparency"):
        row.setdefault("back_" + name, row[name])
    row.setdefault("has_back", False)
    if texture is not None and slots[0] < 0:
        slots[0] = table.add(texture)
    row["texture"] = slots
    return row


def _phong(node: Node, values: FieldValues, prefix: str) -> dict:
    """The Phong terms of a Material (prefix "") or a TwoSidedMaterial's front ("") or
    back ("back") fields: diffuse, specular, emissive (3,), ambient, shininess,
    transparency, the scalars clamped to [0, 1] with a warning."""
    def name(field):
        return prefix + field[0].upper() + field[1:] if prefix else field
    unit = _unit_fields(node, values, [name("shininess"), name("ambientIntensity"),
                                       name("transparency")])
    return dict(diffuse=np.asarray(values.get(node, name("diffuseColor")), float),
                specular=np.asarray(values.get(node, name("specularColor")), float),
                emissive=np.asarray(values.get(node, name("emissiveColor")), float),
                ambient=unit[name("ambientIntensity")], shininess=unit[name("shininess")],
                transparency=unit[name("transparency")])


def _back(terms: dict) -> dict:
    """``terms`` (from :func:`_phong`) as the back-face columns of a material row."""
    return {"back_" + k: v for k, v in terms.items()} | {"has_back": True}


def texture_transform(shape: Node, values: FieldValues) -> np.ndarray | None:
    from x3dtrace.textures.texture import texture_matrix
    appearance = values.get(shape, "appearance")
    node = values.get(appearance, "textureTransform") if appearance is not None else None
    if node is not None and node.type_name == "MultiTextureTransform":
        stages = values.get(node, "textureTransform")       # the first stage's transform
        node = stages[0] if stages else None
    if node is None:
        return None
    get = lambda f: values.get(node, f)  # noqa: E731
    return texture_matrix(get("center"), float(get("rotation")), get("scale"), get("translation"))
