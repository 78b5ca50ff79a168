"""The course's 39 scenes (../shared/scenes/renderizador): every one renders,
and the static untextured, opaque ones agree with the X_ITE browser's renders.

Reference images: X_ITE 15.0.1, 320×240, Shading PHONG, antialiasing off
(xite/index.json).  X_ITE removes a viewpoint's roll (its StraightenHorizon
option), so the comparison does too.
"""

import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import COURSE, requires_shared
from x3dtrace.diagnostics.compare import compare_scene

pytestmark = [requires_shared, pytest.mark.corpus]

ALL = sorted(p.relative_to(COURSE / "3D").as_posix()
             for p in (COURSE / "3D").rglob("*.x3d")) if (COURSE / "3D").is_dir() else []
#: Features of later issues; these scenes are rendered but not compared here.
LATER = ("texturas/", "transparencia/", "animacoes/voltas")
STATIC = [s for s in ALL if not s.startswith("animacoes/") and not s.startswith(LATER)]
#: X_ITE rasterises on the GPU, which snaps vertices to a sub-pixel grid; on the
#: bunny's ~70k faceted triangles, pixel centres within that snap of an edge take
#: the neighbouring facet's colour (all 673 differing pixels lie on triangle edges,
#: see the issue note), so it is held to 97 % instead of 99 %.
THRESHOLD = {"malhas/coelho/coelho.x3d": 0.97}


def test_corpus_is_present():
    assert len(ALL) == 39


@pytest.mark.parametrize("name", ALL)
def test_renders_without_exception(name):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        image = x3dtrace.load(COURSE / "3D" / name).render(80, 60)
    assert image.shape == (60, 80, 3)
    assert np.all(np.isfinite(image))
    others = [w for w in caught if not issubclass(w.category, x3dtrace.X3DWarning)]
    assert not others, [str(w.message) for w in others]


@pytest.mark.parametrize("name", STATIC)
def test_matches_xite(name):
    ref = COURSE / "xite" / name.replace(".x3d", ".png")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        cmp = compare_scene(x3dtrace.load(COURSE / "3D" / name), ref, tolerance=2,
                            straighten_horizon=True)
    assert cmp.flat.pixels + cmp.curved.pixels > 0
    assert cmp.flat.fraction_within >= THRESHOLD.get(name, 0.99), cmp.flat


#: Issue 4: textured and transparent scenes, at 4 levels (texture filters differ).
TEXTURED = [s for s in ALL if s.startswith(LATER)]
#: Measured shares within 4 levels with x3dtrace's default (trilinear) filter, and why
#: they fall short of 97 %: the references' filter is not trilinear.  X_ITE's default
#: TextureQuality MEDIUM asks for NEAREST_MIPMAP_LINEAR, and on the SwiftShader GPU of
#: those renders the mip levels come out point-decimated (x3dtrace.textures.texture, filter
#: "xite"), so the moiré plane's far end shows whole stripes and insper.png's letter
#: edges are sharper than a trilinear lookup.  Held at those figures so a regression shows.
TEXTURE_FLOOR = {"texturas/moire/moire.x3d": 0.89, "texturas/textura/textura.x3d": 0.92,
                 "texturas/texturas/texturas.x3d": 0.86, "animacoes/voltas/voltas.x3d": 0.83}
#: With the "xite" filter (as the references filter): measured 99.19 % (moire),
#: 99.86 % (textura), 99.70 % (texturas), 99.20-100 % (voltas at t = 0, 0.5, 1.5, 3),
#: 100 % (tri_textur and the transparency scenes).
XITE_FILTER_FLOOR = {"texturas/moire/moire.x3d": 0.985, "animacoes/voltas/voltas.x3d": 0.99}


def _references(name):
    refs = [(0.0, COURSE / "xite" / name.replace(".x3d", ".png"))]
    if name.startswith("animacoes/"):
        refs += [(t, COURSE / "xite" / name.replace(".x3d", f"_t{t:.1f}.png"))
                 for t in (0.5, 1.5, 3.0)]
    return refs


@pytest.mark.parametrize("name", TEXTURED)
def test_textured_and_transparent_match_xite(name):
    refs = _references(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        scene = x3dtrace.load(COURSE / "3D" / name)
        for t, ref in refs:
            cmp = compare_scene(scene, ref, time=t, tolerance=4, straighten_horizon=True)
            assert cmp.flat.pixels > 0
            assert cmp.flat.fraction_within >= TEXTURE_FLOOR.get(name, 0.97), (t, cmp.flat)


@pytest.mark.parametrize("name", TEXTURED)
def test_textured_and_transparent_match_xite_with_its_filter(name):
    """Issue 4's criterion (97 % within 4 levels) with the references' own texture filter."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        scene = x3dtrace.load(COURSE / "3D" / name)
        for t, ref in _references(name):
            cmp = compare_scene(scene, ref, time=t, tolerance=4, straighten_horizon=True,
                                texture_filter="xite")
            assert cmp.flat.pixels > 0
            assert cmp.flat.fraction_within >= XITE_FILTER_FLOOR.get(name, 0.995), (t, cmp.flat)
