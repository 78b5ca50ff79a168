"""What an image file says about the render that made it, and the digests it quotes.

    meta = render_metadata(scene, 320, 240, spp=4, time=0.5, options={"viewpoint": "Top"},
                           spec=output_spec("f.png"))
    x3dtrace.save(image, "f.png", metadata=meta)
    read_metadata("f.png")["options_digest"] == meta["options_digest"]

Every still and frame file x3dtrace writes carries one JSON object
(:func:`x3dtrace.output.image.metadata_text`):

* ``x3dtrace`` : the version; ``scene`` : the scene file, resolved (None for a scene
  loaded from a string); ``scene_sha256`` : :func:`scene_digest`, the bytes of every
  file the scene reads (so an edited texture is another scene);
* ``time`` (seconds), ``spp``, ``viewpoint`` (as asked for: a DEF, description,
  index, or None for the first), ``size`` [width, height], ``alpha``, ``pass``
  (``color`` or a render pass), ``format`` (:attr:`OutputSpec.key`: ``png8``, …);
* ``options`` : the render options that can change a pixel, defaults filled in
  (:meth:`x3dtrace.options.RenderOptions.pixel_options`), and ``options_digest`` :
  :func:`options_digest` of those with the size, alpha, encoding and version — the
  digest the cluster keys its frame tasks with.

Nothing in it depends on when, where or how fast the file was made, so the same render
gives the same bytes (a frame of ``animate`` is the file ``render --time`` writes).
``animate --resume`` keeps a frame file only when the :data:`RESUME_KEYS` of its
metadata equal the run's (:func:`matches`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

#: What must agree for ``--resume`` to keep an existing frame file.
RESUME_KEYS = ("x3dtrace", "scene", "scene_sha256", "time", "size", "options_digest")


def _pixel_options(spp: int, options: dict) -> dict:
    from x3dtrace.options import RenderOptions

    return RenderOptions(spp=spp, **options).pixel_options()


def digest(width: int, height: int, spp: int, options: dict, alpha: bool,
           encode: str = "png") -> str:
    """sha256 hex of what, besides the scene and the time, decides a frame's bytes: size,
    alpha, the render options that can change a pixel (spp and ``options`` with the
    defaults filled in, less those declared ``pixels=False`` such as threads:
    :meth:`x3dtrace.options.RenderOptions.pixel_options`), the result's encoding and the
    x3dtrace version."""
    from x3dtrace._version import __version__

    payload = {"x3dtrace": __version__, "width": int(width), "height": int(height),
               "alpha": bool(alpha), "encode": encode,
               "options": _pixel_options(spp, options)}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def options_digest(job, encode: str = "png") -> str:
    """:func:`digest` of a :class:`~x3dtrace.output.sequence.SequenceJob` (or anything
    with its width, height, spp, options and alpha)."""
    return digest(job.width, job.height, job.spp, job.options, job.alpha, encode)


def scene_digest(scene) -> str:
    """sha256 hex of the scene's content: each file it reads (:meth:`x3dtrace.Scene.files`),
    by path and bytes, in order.  A file that cannot be read counts as missing (the
    render reports it)."""
    h = hashlib.sha256(b"x3dtrace-scene-files-1\0")
    for path in scene.files():
        h.update(str(path).encode("utf-8", "surrogateescape") + b"\0")
        try:
            h.update(hashlib.sha256(Path(path).read_bytes()).hexdigest().encode())
        except OSError:
            h.update(b"missing")
        h.update(b"\0")
    return h.hexdigest()


def render_metadata(scene, width: int, height: int, *, spp: int, time: float | None,
                    options: dict, spec, alpha: bool = False, kind: str = "color",
                    scene_sha256: str | None = None) -> dict:
    """The metadata of a render of ``scene`` (a loaded :class:`x3dtrace.Scene`), as the
    module docstring lists it.

    options : RenderOptions keywords but spp (threads and the like do not count);
    spec : the file's :class:`~x3dtrace.output.image.OutputSpec`; time : None leaves
    it out (a sequence adds each frame's); scene_sha256 : :func:`scene_digest` if the
    caller has it already.
    """
    from x3dtrace._version import __version__

    path = scene.path
    meta = {"x3dtrace": __version__,
            "scene": None if path == "<string>" else str(Path(path).resolve()),
            "scene_sha256": scene_sha256 or scene_digest(scene),
            "spp": int(spp), "viewpoint": options.get("viewpoint"),
            "size": [int(width), int(height)], "alpha": bool(alpha), "pass": kind,
            "format": spec.key,
            "options": json.loads(json.dumps(_pixel_options(spp, options), default=repr)),
            "options_digest": digest(width, height, spp, options, alpha, spec.key)}
    if time is not None:
        meta["time"] = float(time)
    return meta


def matches(found: dict, expected: dict, keys=RESUME_KEYS) -> bool:
    """Whether metadata read from a file (``found``) agrees with ``expected`` on ``keys``
    (a key missing from ``found`` disagrees)."""
    return all(k in found and found[k] == expected.get(k) for k in keys)
