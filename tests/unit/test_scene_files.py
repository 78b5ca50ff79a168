"""What a scene reads is recorded, not re-derived (issue #14, item 6): the loader, the
Script loader and the texture cache record every file they open, and ``Scene.files()``
lists them, before any frame is rendered.

"Opened" is measured apart from the code under test, by the interpreter's audit events:
``open`` (builtins.open, io.open, os.open: pathlib and pillow reach them) and
``subprocess.Popen`` (ffmpeg reads movies in a child process: the file after ``-i``).
"""

import os
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

import pytest
from PIL import Image

from tests.conftest import x3d
from x3dtrace import X3DWarning, load

W, H = 48, 36

#: Where the audit hook records, while a test watches (the hook cannot be removed).
_WATCH: dict = {"folder": None, "opened": None}


def _audit(event, args):
    folder, opened = _WATCH["folder"], _WATCH["opened"]
    if folder is None:
        return
    if event == "open":
        path, mode, flags = args
        if isinstance(path, int) or path is None:
            return
        writing = any(c in (mode or "") for c in "wax+") or \
            (isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR))
        paths = [] if writing else [path]
    elif event == "subprocess.Popen":
        argv = [str(a) for a in (args[1] or ())]
        paths = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "-i"]
    else:
        return
    for path in paths:
        target = Path(os.fsdecode(path)).resolve()
        if target.is_relative_to(folder):
            opened.add(target)


_HOOKED: list = []


@contextmanager
def watching(folder):
    """The set of files under ``folder`` opened for reading inside the block."""
    if not _HOOKED:
        sys.addaudithook(_audit)
        _HOOKED.append(True)
    opened: set = set()
    _WATCH.update(folder=Path(folder).resolve(), opened=opened)
    try:
        yield opened
    finally:
        _WATCH.update(folder=None, opened=None)


# -- a scene that reads one file of every kind ----------------------------------------------
def write_png(path: Path, colour, size=(8, 8)):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", size, colour).save(path)


def write_gif(path: Path, colours, seconds_per_frame=0.5):
    """A small animated GIF (ffmpeg reads it as a movie of 1/seconds_per_frame fps)."""
    frames = [Image.new("RGB", (8, 8), c) for c in colours]
    frames[0].save(path, save_all=True, append_images=frames[1:],
                   duration=int(seconds_per_frame * 1000), loop=0)


PROTOS = x3d('<ProtoDeclare name="Tile"><ProtoInterface>'
             '<field name="size" type="SFVec3f" accessType="initializeOnly" value="1 1 1"/>'
             '</ProtoInterface><ProtoBody><Shape>'
             '<Box><IS><connect nodeField="size" protoField="size"/></IS></Box>'
             '<Appearance><Material/><ImageTexture url=\'"stone.png"\'/></Appearance>'
             '</Shape></ProtoBody></ProtoDeclare>')
PART = x3d('<Shape><Sphere radius="0.9"/><Appearance><Material/>'
           '<ImageTexture url=\'"wood.png"\'/></Appearance></Shape>')
TINT_JS = ("// tints a material along the clock\n"
           "function set_fraction(f, timestamp) {\n"
           "    colour = new SFColor(f, 1 - f, 0.5);\n"
           "}\n")
MAIN = x3d(
    '<ExternProtoDeclare name="Tile" url=\'"lib/protos.x3d#Tile"\'>'
    '<field name="size" type="SFVec3f" accessType="initializeOnly"/></ExternProtoDeclare>'
    '<Viewpoint position="0 0 9"/>'
    '<Background skyColor="0.2 0.2 0.3" frontUrl=\'"sky/front.png"\' '
    'backUrl=\'"sky/back.png"\'/>'
    '<TimeSensor DEF="Clock" cycleInterval="2" loop="true"/>'
    '<Script DEF="Tinter" url=\'"scripts/tint.js"\'>'
    '<field name="set_fraction" type="SFFloat" accessType="inputOnly"/>'
    '<field name="colour" type="SFColor" accessType="outputOnly"/></Script>'
    '<Transform translation="-2.2 1.2 0"><ProtoInstance name="Tile">'
    '<fieldValue name="size" value="1.4 1.4 1.4"/></ProtoInstance></Transform>'
    '<Transform translation="2.2 1.2 0"><Inline url=\'"parts/part.x3d"\'/></Transform>'
    '<Transform translation="-2.2 -1.4 0"><Shape><Box/><Appearance><Material/>'
    '<ImageTexture url=\'"textures/main.png"\'/></Appearance></Shape></Transform>'
    '<Transform translation="2.2 -1.4 0"><Shape><Box/><Appearance><Material/>'
    '<MovieTexture url=\'"movie.gif"\' loop="true"/></Appearance></Shape></Transform>'
    '<Transform translation="0 0 1"><Shape><Sphere radius="0.6"/><Appearance>'
    '<Material DEF="Tinted"/></Appearance></Shape></Transform>'
    '<ROUTE fromNode="Clock" fromField="fraction_changed" toNode="Tinter" '
    'toField="set_fraction"/>'
    '<ROUTE fromNode="Tinter" fromField="colour" toNode="Tinted" toField="diffuseColor"/>')

#: Every file of :func:`every_kind_scene`, relative to its folder.
EVERY_FILE = ("main.x3d", "lib/protos.x3d", "lib/stone.png", "parts/part.x3d",
              "parts/wood.png", "scripts/tint.js", "textures/main.png", "movie.gif",
              "sky/front.png", "sky/back.png")


def every_kind_scene(folder: Path) -> Path:
    """folder/main.x3d using an ExternProto (whose body has a texture of its own), an
    Inline (likewise), an ImageTexture, a MovieTexture (GIF), a Background panorama and
    a Script in a .js file; plus an unused image no URL names."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "lib").mkdir()
    (folder / "lib" / "protos.x3d").write_text(PROTOS)
    write_png(folder / "lib" / "stone.png", (90, 90, 200))
    (folder / "parts").mkdir()
    (folder / "parts" / "part.x3d").write_text(PART)
    write_png(folder / "parts" / "wood.png", (180, 120, 60))
    (folder / "scripts").mkdir()
    (folder / "scripts" / "tint.js").write_text(TINT_JS)
    write_png(folder / "textures" / "main.png", (40, 160, 40))
    write_png(folder / "textures" / "unused.png", (1, 2, 3))
    write_gif(folder / "movie.gif", [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)])
    write_png(folder / "sky" / "front.png", (250, 200, 40), size=(16, 16))
    write_png(folder / "sky" / "back.png", (40, 200, 250), size=(16, 16))
    (folder / "main.x3d").write_text(MAIN)
    return folder / "main.x3d"


# -- the record ----------------------------------------------------------------------------
def test_scene_files_are_the_files_loading_and_rendering_one_frame_open(tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="MovieTexture needs the video extra")
    main = every_kind_scene(tmp_path / "scene")
    folder = main.parent.resolve()
    with warnings.catch_warnings():
        warnings.simplefilter("error", X3DWarning)           # the scene is clean
        with watching(folder) as loading:
            scene = load(main)
        listed = scene.files()                              # before any frame
        with watching(folder) as rendering:
            scene.render(W, H, time=0.25)
    expected = {folder / name for name in EVERY_FILE}
    assert loading | rendering == expected                  # the hook sees every kind
    assert listed == sorted(expected)
    assert scene.files() == listed                          # rendering added nothing new
    # where each record lives: the loader's on the graph, the render's on the cache
    assert {read.path for read in scene.graph.files} == loading
    assert scene._textures.files() == rendering


def test_a_string_scene_lists_what_it_reads_but_not_itself(tmp_path):
    main = every_kind_scene(tmp_path / "scene")
    folder = main.parent.resolve()
    from x3dtrace import loads

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", X3DWarning)
        scene = loads(MAIN, base_dir=folder)
    assert scene.files() == sorted(folder / n for n in EVERY_FILE if n != "main.x3d")


def test_a_texture_url_a_script_changes_is_listed_once_a_frame_reads_it(tmp_path):
    """The list before rendering holds the URLs as loaded; a frame that reads another
    file (here a Script sets the url) adds it to Scene.files()."""
    write_png(tmp_path / "first.png", (200, 10, 10))
    write_png(tmp_path / "second.png", (10, 200, 10))
    (tmp_path / "swap.js").write_text(
        'function initialize() { newUrl = new MFString("second.png"); }\n')
    main = tmp_path / "swap.x3d"
    main.write_text(x3d(
        '<Viewpoint position="0 0 4"/>'
        '<Script DEF="Swap" url=\'"swap.js"\'>'
        '<field name="newUrl" type="MFString" accessType="outputOnly"/></Script>'
        '<Shape><Box/><Appearance><ImageTexture DEF="Tex" url=\'"first.png"\'/></Appearance>'
        '</Shape><ROUTE fromNode="Swap" fromField="newUrl" toNode="Tex" toField="url"/>'))
    folder = tmp_path.resolve()
    scene = load(main)
    assert scene.files() == [folder / "first.png", folder / "swap.js", folder / "swap.x3d"]
    with watching(folder) as rendering:
        scene.render(8, 8, time=0.5)
    assert rendering == {folder / "second.png"}
    assert scene.files() == [folder / n for n in ("first.png", "second.png", "swap.js",
                                                  "swap.x3d")]


def test_listing_files_warns_nothing_and_records_each_url_that_named_a_file(tmp_path):
    main = every_kind_scene(tmp_path / "scene")
    scene = load(main)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene.files()
        reads = scene.file_reads()
    script = next(r for r in reads if r.path.name == "tint.js")
    assert (script.url, script.label, script.field) == ("scripts/tint.js", "Script 'Tinter'",
                                                        "url")
    assert script.loc.path == str(main.resolve()) and script.loc.line == 1
    front = next(r for r in reads if r.path.name == "front.png")
    assert (front.url, front.field) == ("sky/front.png", "frontUrl")
    assert all(r.copy_problem() is None for r in reads)
