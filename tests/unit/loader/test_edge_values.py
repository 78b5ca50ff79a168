"""Values at the edges of parsing: huge integer literals, documents nested to the depth
limit, scene files that are devices or too big: each a one-line X3DError, never a
Python error (ValueError, RecursionError, MemoryError)."""

import os
import threading
import time

import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError


def write(tmp_path, text, name="scene.x3d"):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- integer literals with thousands of digits ---------------------------------------------
HUGE_HEX = "0x" + "f" * 5000
HUGE_DEC = "9" * 5000


@pytest.mark.parametrize("literal", [HUGE_HEX, HUGE_DEC, "-" + HUGE_DEC, "0x1" + "0" * 4999])
def test_a_huge_integer_in_an_mfint32_names_field_and_line(tmp_path, literal):
    path = write(tmp_path, x3d(f'\n<Shape>\n<IndexedFaceSet coordIndex="0 1 {literal} -1">'
                               '<Coordinate point="0 0 0 1 0 0 0 1 0"/></IndexedFaceSet></Shape>'))
    start = time.perf_counter()
    with pytest.raises(X3DError, match=r"scene\.x3d:3: IndexedFaceSet\.coordIndex: bad MFInt32 "
                                       r"value .*is outside the 32-bit range of MFInt32") as err:
        x3dtrace.load(path)
    assert time.perf_counter() - start < 1
    assert len(str(err.value)) < 300                # the literal is clipped, not printed


def test_a_huge_integer_in_an_sfint32_and_in_classic(tmp_path):
    path = write(tmp_path, x3d(f'\n<Switch whichChoice="{HUGE_HEX}"/>'))
    with pytest.raises(X3DError, match=r"scene\.x3d:2: Switch\.whichChoice: .*outside the "
                                       r"32-bit range"):
        x3dtrace.load(path)
    path = write(tmp_path, f"#X3D V3.3 utf8\n\nSwitch {{ whichChoice {HUGE_DEC} }}\n",
                 "scene.x3dv")
    with pytest.raises(X3DError, match=r"scene\.x3dv:3: Switch\.whichChoice: .*outside the "
                                       r"32-bit range"):
        x3dtrace.load(path)


def test_a_huge_integer_in_an_sfimage(tmp_path):
    path = write(tmp_path, x3d(f'<Shape><Appearance>\n<PixelTexture image="1 1 1 {HUGE_HEX}"/>'
                               '</Appearance><Box/></Shape>'))
    with pytest.raises(X3DError, match=r"scene\.x3d:2: PixelTexture\.image: .*SFImage value "
                                       r"0xfff.* is outside the 32-bit range"):
        x3dtrace.load(path)


def test_long_but_small_integers_still_read():
    from x3dtrace.model import fields as F

    assert list(F.MFInt32.parse("0x00000000000000000000007fffffff -0000000000000000000002147483648"
                                " +0000000000000000000000000001")) == [2**31 - 1, -2**31, 1]


# -- nesting just under and at the depth limit ------------------------------------------------
def at_depth(frames, fn):
    """Call ``fn`` with ``frames`` more Python frames on the stack (as a command line, a
    test runner or a worker has below the loader)."""
    if frames == 0:
        return fn()
    return at_depth(frames - 1, fn)


PROTO = ('<ProtoDeclare name="P"><ProtoInterface><field name="c" type="MFNode" '
         'accessType="inputOutput"/></ProtoInterface><ProtoBody><Group><IS><connect '
         'nodeField="children" protoField="c"/></IS></Group></ProtoBody></ProtoDeclare>')


def nested(kind, n):
    leaf = "<Shape><Box/></Shape>"
    if kind == "xml":
        return x3d("<Transform>" * n + leaf + "</Transform>" * n), "x3d"
    if kind == "fieldValue":
        return x3d(PROTO + '<ProtoInstance name="P"><fieldValue name="c">' * n + leaf
                   + "</fieldValue></ProtoInstance>" * n), "x3d"
    if kind == "script":
        return x3d('<Script><field name="n" type="SFNode" accessType="initializeOnly">' * n
                   + leaf + "</field></Script>" * n), "x3d"
    if kind == "classic":
        return ("#X3D V3.3 utf8\n" + "Transform { children [ " * n + "Shape { geometry Box {} }"
                + " ] }" * n), "x3dv"
    if kind == "classic-proto":
        return ("#X3D V3.3 utf8\nPROTO P [ inputOutput MFNode c [] ] { Group { children IS c } }\n"
                + "P { c [ " * n + "Shape { geometry Box {} }" + " ] }" * n), "x3dv"
    if kind == "classic-script":
        return ("#X3D V3.3 utf8\n" + "Script { initializeOnly SFNode n " * n + "Shape {}"
                + " }" * n), "x3dv"
    raise AssertionError(kind)


@pytest.mark.parametrize("kind", ["xml", "fieldValue", "script", "classic", "classic-proto",
                                  "classic-script"])
@pytest.mark.parametrize("n", [60, 120, 200, 250, 254, 255, 256])
def test_nesting_up_to_the_limit_never_overflows_the_stack(tmp_path, quiet, kind, n):
    text, suffix = nested(kind, n)
    path = write(tmp_path, text, f"scene.{suffix}")

    def load_and_render():
        try:
            scene = x3dtrace.load(path)
        except X3DError as exc:
            assert "nest deeper than 256" in str(exc)
            return False
        scene.files()
        scene.render(2, 2)
        return True

    loaded = at_depth(150, load_and_render)      # raises RecursionError if the bound is wrong
    if kind in ("xml", "classic") and n <= 254:
        assert loaded                            # under the limit: it loads and renders


def test_use_counts_the_depth_of_the_node_it_names(tmp_path):
    """A USE puts its node's whole depth where it stands, as rendering walks it: a chain of
    USEs, each under 200 more groups, reaches 1000 levels in a few kilobytes."""
    body = '<Group DEF="L0">' + "<Group>" * 199 + "<Shape><Box/></Shape>" + "</Group>" * 200
    for i in range(1, 5):
        body += f'<Group DEF="L{i}">' + "<Group>" * 199 + f'<Group USE="L{i - 1}"/>' \
            + "</Group>" * 200
    path = write(tmp_path, x3d(body))
    with pytest.raises(X3DError, match=r"scene\.x3d:1: Group USE 'L0': elements nest deeper "
                                       r"than 256 .*Group 'L0', 202 levels deep, stands at "
                                       r"level 201"):
        at_depth(150, lambda: x3dtrace.load(path))


# -- scene files that are not files ------------------------------------------------------------
@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_dev_zero_as_the_scene_is_refused_at_once():
    start = time.perf_counter()
    with pytest.raises(X3DError, match=r"^cannot read /dev/zero: it is a device"):
        x3dtrace.load("/dev/zero")
    assert time.perf_counter() - start < 1


def test_a_file_over_the_size_limit_is_refused_before_reading(tmp_path):
    path = write(tmp_path, x3d("<Shape><Box/></Shape>" * 100))
    with pytest.raises(X3DError, match=r"scene\.x3d is \d+ bytes, over the limit of 1000"):
        x3dtrace.load(path, max_file_bytes=1000)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs named pipes")
def test_a_pipe_is_read_up_to_the_limit_only(tmp_path):
    fifo = tmp_path / "scene.x3d"
    os.mkfifo(fifo)
    sent = []

    def endless_writer():
        try:
            with open(fifo, "wb") as out:
                for _ in range(10_000):                  # 640 MB if nobody stops reading
                    out.write(b" " * 65536)
                    sent.append(1)
        except BrokenPipeError:
            pass

    writer = threading.Thread(target=endless_writer, daemon=True)
    writer.start()
    with pytest.raises(X3DError, match=r"scene\.x3d is more than 100000 bytes, the limit"):
        x3dtrace.load(fifo, max_file_bytes=100_000)
    writer.join(5)
    assert len(sent) < 100
