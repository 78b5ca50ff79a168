"""Fuzzing the loader and renderer with hypothesis: x3dtrace's only failure is X3DError.

Two properties, both about untrusted input:

* **Fields.**  Every field type in ``fields.BY_NAME`` given any string either
  returns a value of its documented shape (``fields.py`` module docstring) or
  raises ``FieldParseError``: never another exception, never a NaN.
* **Documents.**  Random small X3D documents built from ``nodes.REGISTRY``
  (random attributes, children, DEF/USE, ROUTEs; sometimes byte-mutated)
  load and render at 16×16, or fail with ``X3DError``.  The only warnings
  are ``X3DWarning``; a render never produces a non-finite pixel (which
  render.py reports as an "internal error").
* **Classic encoding.**  Classic VRML files (.x3dv/.wrl, with PROTO, IS,
  ROUTE) with random tokens deleted, inserted, replaced or duplicated: the
  same property.

The strategies and checks are module-level so that ``tools/fuzz_long.py``
runs the very same ones, with fresh random examples, for as long as it is
asked; what it finds becomes a named regression test (see
tests/stability/test_geometry_degenerate.py).  Here the examples are
derandomized (the same ones every run, so CI is reproducible) and budgeted to
keep this file under ~15 s on 2 cores (``max_examples``; ``deadline=None``
because a first render builds Embree's thread pool and compiles kernels).
"""

from __future__ import annotations

import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from lxml import etree

import x3dtrace
from x3dtrace.model import fields as F
from x3dtrace.model.errors import X3DError, X3DWarning
from x3dtrace.model.nodes import REGISTRY, Access

# -- field strings ------------------------------------------------------------------------

#: Tokens that probe each parser's edges: huge and out-of-range integers, hex,
#: non-finite spellings, Unicode digits, Python-only syntax (``1_0``), quotes.
EDGE_TOKENS = ["0", "-1", "1", "+1", "1.", ".5", "-.5e-3", "1e308", "1e309", "-1e400", "nan",
               "NaN", "inf", "-Infinity", "0x1F", "0XFF", "0x", "0xFFFFFFFF", "0x100000000",
               "2147483647", "2147483648", "-2147483648", "-2147483649",
               "99999999999999999999999", "1_0", "\u0663", "\uff11", "TRUE", "FALSE", "true",
               "maybe", '"a"', '"a\\"b"', '"', "\\", ",", ",,", "1,2", "e", "1e", "--1",
               "0b1", "0o7", "1j", "\u00a0", "\t", "\n", "1 1 1"]


def xml_safe(text: str) -> str:
    """``text`` without the characters XML 1.0 cannot carry in an attribute."""
    return "".join(ch for ch in text if ch in "\t\n\r" or (
        "\x20" <= ch <= "\ud7ff" or "\ue000" <= ch <= "\ufffd" or ch >= "\U00010000"))


field_text = st.one_of(
    st.text(max_size=40),
    st.lists(st.sampled_from(EDGE_TOKENS), max_size=12).map(" ".join),
    st.lists(st.one_of(st.sampled_from(EDGE_TOKENS),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr),
                       st.integers().map(str)), max_size=12).map(" ".join),
)


def _check_value(ft: F.FieldType, value) -> None:
    """A parsed value has the shape and dtype fields.py documents, and no NaN/inf."""
    if ft.kind == "bool":
        assert isinstance(value, tuple if ft.multi else bool)
        return
    if ft.kind == "string":
        assert isinstance(value, tuple if ft.multi else str)
        return
    if ft.kind == "image":
        w, h, c, pixels = value
        assert w >= 0 and h >= 0 and 0 <= c <= 4 and pixels.shape == (w * h,)
        return
    if not ft.multi and ft.width == 1:
        assert isinstance(value, int if ft.kind == "int" else float)
        value = np.array([value])
    else:
        assert isinstance(value, np.ndarray) and not value.flags.writeable
        assert value.dtype == (np.int64 if ft.kind == "int" else np.float64)
        if ft.multi:
            assert value.shape[1:] == (() if ft.width == 1 else (ft.width,))
        else:
            assert value.shape == (ft.width,)
    if ft.kind == "float":
        assert np.all(np.isfinite(value))
        if ft.single:
            assert np.all(np.abs(value) <= F.FLT_MAX), "beyond single precision"
    else:
        assert np.all((value >= -2**31) & (value < 2**31)), "SFInt32 is a 32-bit integer"


def check_field(name: str, text: str) -> None:
    """The property for one field string: a checked value, or FieldParseError."""
    ft = F.BY_NAME[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # a numpy RuntimeWarning is a finding too
        try:
            value = ft.parse(text)
        except F.FieldParseError:
            return
    _check_value(ft, value)


PARSEABLE = sorted(F.BY_NAME)


#: CI runs a fixed sequence of examples (reproducible, no example database); the
#: exploring runs are tools/fuzz_long.py's, whose findings become named tests.
CI = dict(deadline=None, derandomize=True, database=None)


@settings(max_examples=1500, **CI)
@given(name=st.sampled_from(PARSEABLE), text=field_text)
def test_field_parse_gives_value_or_field_parse_error(name, text):
    check_field(name, text)


# -- random documents ---------------------------------------------------------------------

NUMBERS = st.one_of(
    st.sampled_from([0.0, 1.0, -1.0, 0.5, 2.0, 3.0, -0.25, 1e-6, 1e-30, 1e6, 1e30, 3.14159]),
    st.floats(-10, 10, allow_nan=False, width=32),
)
INTS = st.one_of(st.integers(-2, 12), st.sampled_from([-1, 0, 2**31 - 1, -2**31]))
NAMES = st.sampled_from(["a", "b", "c", "vp", "t"])


@st.composite
def _value_text(draw, ft: F.FieldType, field_name: str) -> str:
    """A mostly well-formed attribute string for a field of type ``ft``."""
    if draw(st.integers(0, 59)) == 59:              # now and then, anything at all
        return xml_safe(draw(field_text))
    if ft.kind == "bool":
        pick = st.sampled_from(["TRUE", "FALSE", "true", "false"])
        n = draw(st.integers(0, 4)) if ft.multi else 1
        return " ".join(draw(pick) for _ in range(n))
    if ft.kind == "string":
        if "url" in field_name.lower():
            urls = st.sampled_from(["missing.x3d", "../x.x3d", "/etc/passwd",
                                    "file:///etc/passwd", "http://127.0.0.1:9/x.x3d", "",
                                    "sub/../missing.x3d", "a" * 300, "file:", "file://",
                                    "data:image/png;base64,AAAA", "."])
            return " ".join(f'"{u}"' for u in draw(st.lists(urls, max_size=3)))
        words = st.one_of(NAMES, st.sampled_from(["EXAMINE", "ANY", "LINEAR", "AUTO", ""]),
                          st.text(alphabet=st.characters(min_codepoint=32,
                                                         max_codepoint=0x2FF), max_size=8))
        if ft.multi:
            return " ".join('"' + w.replace("\\", "\\\\").replace('"', '\\"') + '"'
                            for w in draw(st.lists(words, max_size=3)))
        return draw(words)
    if ft.kind == "image":
        w, h, c = draw(st.integers(0, 3)), draw(st.integers(0, 3)), draw(st.integers(0, 4))
        top = (1 << (8 * max(c, 1))) - 1
        pixels = draw(st.lists(st.integers(0, top), min_size=w * h, max_size=w * h))
        return " ".join(str(v) for v in [w, h, c] + [hex(p) for p in pixels])
    per = ft.width
    count = draw(st.integers(0, 9)) if ft.multi else 1
    numbers = INTS if ft.kind == "int" else NUMBERS
    values = [draw(numbers) for _ in range(per * count)]
    if field_name.lower().endswith("index"):
        values = [draw(st.integers(-1, 9)) for _ in range(draw(st.integers(0, 24)))]
    return " ".join(repr(v) if isinstance(v, float) else str(v) for v in values)


CHILD_TYPES: dict[str, list[str]] = {}
for _name, _type in REGISTRY.items():
    CHILD_TYPES.setdefault(_type.container_field, []).append(_name)
ALL_TYPES = sorted(REGISTRY)
#: Top-level picks, weighted toward what renders.
TOP = (["Shape"] * 16 + ["Transform"] * 8 + ["Group", "Switch", "Viewpoint", "OrthoViewpoint",
       "DirectionalLight", "PointLight", "SpotLight", "NavigationInfo", "Background",
       "TimeSensor", "Inline", "Collision", "Anchor", "StaticGroup"]
       + sorted(n for n, t in REGISTRY.items() if "interpolator" in t.roles))


USUAL_CONTENT = {"geometry", "appearance", "material", "coord", "children", "color", "normal",
                 "texCoord"}


def _candidates(field_name: str) -> list[str]:
    if field_name == "geometry":
        return sorted(n for n, t in REGISTRY.items() if "geometry" in t.roles)
    if field_name == "children":
        return TOP
    return CHILD_TYPES.get(field_name) or CHILD_TYPES["children"]


@st.composite
def node_element(draw, type_name: str, depth: int, defs: list):
    """An lxml element for a node of ``type_name`` with random fields and children."""
    nt = REGISTRY[type_name]
    same = [name for t, name in defs if t == type_name]
    if same and draw(st.integers(0, 5)) == 5:
        elem = etree.Element(type_name, USE=draw(st.sampled_from(same)))
        return elem
    elem = etree.Element(type_name)
    plain = sorted(n for n, s in nt.fields.items() if not s.type.is_node)
    for field_name in draw(st.lists(st.sampled_from(plain), max_size=5, unique=True)) \
            if plain else []:
        spec = nt.fields[field_name]
        elem.set(field_name, draw(_value_text(spec.type, field_name)))
    if draw(st.integers(0, 15)) == 15:
        elem.set("notAField", "1")
    node_fields = sorted(n for n, s in nt.fields.items()
                         if s.type.is_node and s.access is not Access.IN and n != "metadata")
    if depth < 3 and node_fields and "inline" not in nt.roles:
        # Usual content (a Shape's geometry, a Transform's children) most of the time.
        # (Hypothesis favours small draws, so 0 means the common case.)
        chosen = [n for n in node_fields
                  if (draw(st.integers(0, 3)) < 3 if n in USUAL_CONTENT
                      else draw(st.integers(0, 12)) == 12)]
        for field_name in chosen:
            spec = nt.fields[field_name]
            n_children = draw(st.integers(1, 3)) if spec.type.multi else 1
            for _ in range(n_children):
                if draw(st.integers(0, 9)) == 9:
                    child_type = draw(st.sampled_from(ALL_TYPES))   # anything, anywhere
                else:
                    child_type = draw(st.sampled_from(_candidates(field_name)))
                child = draw(node_element(child_type, depth + 1, defs))
                if REGISTRY[child_type].container_field != field_name or \
                        draw(st.integers(0, 7)) == 7:
                    child.set("containerField", field_name)
                elem.append(child)
    if draw(st.integers(0, 2)) == 0:
        name = f"{draw(NAMES)}{len(defs)}"
        elem.set("DEF", name)
        defs.append((type_name, name))
    return elem


@st.composite
def route_element(draw, defs: list):
    (src_type, src), (dst_type, dst) = draw(st.sampled_from(defs)), draw(st.sampled_from(defs))
    outs = [n for n, s in REGISTRY[src_type].fields.items()
            if s.access in (Access.OUT, Access.INOUT)] or ["nothing"]
    ins = [n for n, s in REGISTRY[dst_type].fields.items()
           if s.access in (Access.IN, Access.INOUT)] or ["nothing"]
    from_field = draw(st.sampled_from(sorted(outs)))
    out_type = REGISTRY[src_type].fields.get(from_field)
    matching = [n for n in ins if out_type is not None
                and REGISTRY[dst_type].fields[n].type is out_type.type]
    to_field = draw(st.sampled_from(sorted(matching))) \
        if matching and draw(st.integers(0, 3)) > 0 else draw(st.sampled_from(sorted(ins)))
    if draw(st.booleans()):
        from_field = from_field if from_field.endswith("_changed") else from_field + "_changed"
    return etree.Element("ROUTE", fromNode=src, fromField=from_field, toNode=dst,
                         toField=to_field)


@st.composite
def documents(draw) -> bytes:
    """A small random X3D document, serialised (sometimes byte-mutated)."""
    defs: list = []
    root = etree.Element("X3D", version=draw(st.sampled_from(["3.3", "4.0", "3.0", "x"])))
    scene = etree.SubElement(root, "Scene")
    for type_name in draw(st.lists(st.sampled_from(TOP), min_size=1, max_size=5)):
        scene.append(draw(node_element(type_name, 0, defs)))
    if defs:
        for _ in range(draw(st.integers(0, 3))):
            scene.append(draw(route_element(defs)))
    data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    prolog = draw(st.sampled_from(PROLOGS))
    if prolog:
        head, rest = data.split(b"?>", 1)
        data = head + b"?>" + prolog.encode() + rest
    if draw(st.integers(0, 29)) == 29:
        # Byte-level damage: the loader must still say X3DError, not crash.
        data = bytearray(data)
        start = data.index(b"<X3D")
        for _ in range(draw(st.integers(1, 4))):
            pos = draw(st.integers(start, len(data) - 1))
            data[pos] = draw(st.integers(0, 255))
        data = bytes(data)
    return data


#: DOCTYPE lines: none (most often), the standard one, and refused ones.
PROLOGS = [""] * 6 + [
    '<!DOCTYPE X3D PUBLIC "ISO//Web3D//DTD X3D 3.3//EN" '
    '"http://www.web3d.org/specifications/x3d-3.3.dtd">',
    '<!DOCTYPE X3D [<!ENTITY e "1 2 3">]>',
    '<!DOCTYPE X3D SYSTEM "missing.dtd">',
    '<!DOCTYPE X3D [<!ELEMENT X3D ANY><!ATTLIST Box size CDATA "9 9 9">]>',
]
TIMES = st.sampled_from([0.0, 0.5, 1.0, 2.75, 1e4, 1e300, -1e300])


def check_document(data: bytes, time: float, base_dir: str) -> None:
    """Load and render ``data`` at 16×16: success or X3DError, X3DWarning only."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = x3dtrace.loads(data, base_dir=base_dir)
            stage = "render"
            result = scene.render_result(16, 16, spp=1, time=time, threads=1)
        except X3DError as exc:
            assert "internal error" not in str(exc), str(exc)
            event(f"X3DError at {stage if 'scene' in locals() else 'load'}")
        else:
            image = result.color
            assert image.shape == (16, 16, 3) and np.all(np.isfinite(image))
            event("rendered " + ("with triangles in view" if (result.tri >= 0).any()
                                 else "background only"))
    others = [f"{w.category.__name__}: {w.message}" for w in caught
              if not issubclass(w.category, X3DWarning)]
    assert not others, others


@pytest.fixture(scope="module")
def empty_dir():
    with tempfile.TemporaryDirectory() as folder:
        yield folder


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.data_too_large], **CI)
@given(data=documents(), time=TIMES)
def test_random_documents_load_and_render_or_fail_with_x3derror(empty_dir, data, time):
    check_document(data, time, empty_dir)


# -- Classic VRML encoding ----------------------------------------------------------------

_ROOT = Path(__file__).resolve().parents[2]
CLASSIC_SEEDS = [(_ROOT / "scenes" / name).read_text() for name in ("cube.x3dv", "cube.wrl")
                 if (_ROOT / "scenes" / name).exists()] + ["""#X3D V3.3 utf8
PROTO Ball [ initializeOnly SFFloat r 0.7 inputOutput SFColor c 1 0 0 ]
{ Shape { appearance Appearance { material Material { diffuseColor IS c } }
          geometry Sphere { radius IS r } } }
DEF T Transform { translation 1 0 0 children [ Ball { r 0.5 } DEF B Ball { } ] }
DEF TS TimeSensor { loop TRUE cycleInterval 2 }
DEF PI PositionInterpolator { key [ 0 1 ] keyValue [ 0 0 0 1 1 1 ] }
ROUTE TS.fraction_changed TO PI.set_fraction
ROUTE PI.value_changed TO T.set_translation
Shape { geometry IndexedFaceSet { coordIndex [ 0 1 2 -1 ]
        coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } } }
"""]
_CLASSIC_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[{}\[\]]|[^\s{}\[\],]+|,')
CLASSIC_VOCABULARY = (["{", "}", "[", "]", '"', '""', "DEF", "USE", "IS", "ROUTE", "TO", "PROTO",
                       "EXTERNPROTO", "a", "T", "B", "TS.fraction_changed", "#", "\n",
                       "children", "url", '"x.wrl"', '"http://127.0.0.1:9/y.wrl"', "field",
                       "eventIn", "exposedField", "SFFloat", "MFNode", "SFNode", "NULL"]
                      + EDGE_TOKENS + ALL_TYPES)


@st.composite
def classic_documents(draw) -> bytes:
    """A Classic-encoded scene with a few random token edits (keeping its header)."""
    head, body = draw(st.sampled_from(CLASSIC_SEEDS)).split("\n", 1)
    tokens = _CLASSIC_TOKEN.findall(body)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.integers(0, 3))
        i = draw(st.integers(0, max(0, len(tokens) - 1)))
        if op == 0 and tokens:
            del tokens[i]
        elif op == 1:
            tokens.insert(i, draw(st.sampled_from(CLASSIC_VOCABULARY)))
        elif op == 2 and tokens:
            tokens[i] = draw(st.sampled_from(CLASSIC_VOCABULARY))
        elif tokens:
            tokens.insert(i, tokens[draw(st.integers(0, len(tokens) - 1))])
    return (head + "\n" + " ".join(tokens)).encode()


def check_classic(data: bytes, time: float, base_dir: str) -> None:
    check_document(data, time, base_dir)


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow], **CI)
@given(data=classic_documents(), time=TIMES)
def test_mutated_classic_files_load_and_render_or_fail_with_x3derror(empty_dir, data, time):
    check_classic(data, time, empty_dir)
