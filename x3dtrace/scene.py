"""The public facade: ``load(path)`` → :class:`Scene`, ``scene.render(w, h)``.

Loading a scene needs the loader and the animation stage only: the renderer
(:mod:`x3dtrace.render`, and the frame, trace and shading stages below it) is
imported by the first :meth:`Scene.render_result`, so ``probe --field`` and the
other commands that only read a scene never load it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from x3dtrace.animation import events
from x3dtrace.loader.xml import LoadOptions, load_file, load_string
from x3dtrace.model.nodes import SceneGraph
from x3dtrace.textures.texture import TextureCache

if TYPE_CHECKING:
    import numpy as np

    from x3dtrace.frame.camera import ViewpointInfo
    from x3dtrace.render import RenderResult


class Scene:
    """A loaded X3D scene.  Rendering never changes it; frames are independent.

    It keeps a tessellation cache keyed by immutable values, so rendering many
    frames of an animation re-tessellates only the geometry that changed (made,
    with the accelerator cache, by the first render).
    """

    def __init__(self, graph: SceneGraph, allow_outside=()):
        events.check(graph)
        self.graph = graph
        self._cache = None            # TessellationCache, on first render
        self._textures = TextureCache()
        self._accels = None           # AcceleratorCache, on first render
        base = Path(graph.path).resolve().parent if graph.path != "<string>" else Path.cwd()
        self.resource_roots = (str(base),) + tuple(str(Path(p).resolve()) for p in allow_outside)

    @property
    def path(self) -> str:
        return self.graph.path

    def file_reads(self) -> list:
        """How the scene names each file it reads: the loader's record
        (:attr:`~x3dtrace.model.nodes.SceneGraph.files`: the scene file, Inline,
        ExternProto and Script files) and every texture, movie and Background image URL
        resolved as rendering resolves it (:func:`x3dtrace.frame.appearance.texture_files`,
        with :attr:`resource_roots`), as :class:`~x3dtrace.model.urls.FileRead`s (file,
        URL, file:line, node, field), loader's first."""
        from x3dtrace.frame.appearance import texture_files

        return list(self.graph.files) + texture_files(self.graph, self.resource_roots)

    def files(self, reads: list | None = None) -> list[Path]:
        """Every file this scene reads, resolved, each once, sorted: what loading read,
        what rendering will read for its textures, movies and panoramas (known before
        any frame is rendered: :meth:`file_reads`), and what rendering has read so far
        (the texture cache's record, which adds a URL a ROUTE or Script changed once a
        frame has used it).  The cluster bundle ships exactly this list.

        reads : a :meth:`file_reads` list the caller already made (saves resolving every
        URL again)."""
        paths = {read.path for read in (self.file_reads() if reads is None else reads)}
        paths.update(self._textures.files())
        return sorted(paths)

    @property
    def viewpoints(self) -> list[ViewpointInfo]:
        """Every bindable Viewpoint and OrthoViewpoint at t = 0, in the order the
        ``viewpoint=`` option counts them (an int, or its digits, picks one by
        :attr:`~x3dtrace.frame.camera.ViewpointInfo.index`): index, type, DEF,
        description, position, orientation, fieldOfView, the world pose and where
        each is declared (:meth:`viewpoints_at` for another time)."""
        return self.viewpoints_at(0.0)

    def viewpoints_at(self, time: float = 0.0, seed_splines: bool = False) -> list[ViewpointInfo]:
        """:attr:`viewpoints` with the field values at ``time`` seconds (a ROUTE may move
        a viewpoint or change a Switch's choice)."""
        from x3dtrace.animation.values import evaluate
        from x3dtrace.frame.flatten import viewpoint_list

        return viewpoint_list(self.graph, evaluate(self.graph, time, seed_splines))

    def render_result(self, width: int, height: int, spp: int = 1, time: float = 0.0,
                      **options) -> RenderResult:
        """Render with full detail: colour, coverage, the flattened frame, timings."""
        from x3dtrace.frame.shapes import TessellationCache
        from x3dtrace.render import AcceleratorCache, RenderOptions, render_frame

        if self._cache is None:
            self._cache, self._accels = TessellationCache(), AcceleratorCache()
        options.setdefault("resource_roots", self.resource_roots)
        opts = RenderOptions(spp=spp, **options)
        return render_frame(self.graph, width, height, time, opts, self._cache, self._textures,
                            self._accels)

    def render(self, width: int, height: int, spp: int = 1, time: float = 0.0,
               **options) -> np.ndarray:
        """(height, width, 3) float32 linear, unclamped colour at ``time`` seconds.

        Options: viewpoint (DEF, description or index), camera (a CameraOverride or a
        dict: position, orientation, look_at, fov), tessellation, tolerance_px,
        threads, max_memory_bytes (the render's memory budget: the image's buffers, its
        textures and meshes are counted before they are allocated, and a render that
        would need more is an :class:`~x3dtrace.model.errors.X3DError` naming what;
        default the smaller of 4 GiB and half the machine's memory), … (see
        :class:`~x3dtrace.options.RenderOptions`).
        """
        return self.render_result(width, height, spp, time, **options).color


def load(path, allow_outside=(), **limits) -> Scene:
    """Load an X3D file (XML, Classic VRML .x3dv or VRML97 .wrl).  Raises :class:`~x3dtrace.model.errors.X3DError`."""
    return Scene(load_file(path, LoadOptions(allow_outside=tuple(allow_outside), **limits)),
                 allow_outside)


def loads(text, base_dir=".", **limits) -> Scene:
    """Load X3D from a string (Inline and texture URLs resolve against ``base_dir``)."""
    scene = Scene(load_string(text, base_dir=base_dir, options=LoadOptions(**limits)))
    scene.resource_roots = (str(Path(base_dir).resolve()),)
    return scene
