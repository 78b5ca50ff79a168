"""One memory budget per render (issue #17, "running out of memory on textures, triangles or
image size that are each within the documented limits"): the bytes a texture, a mesh and
the image's buffers will take are counted before they are allocated, against
``max_memory_bytes`` (``--max-memory``), and going over is one X3DError naming what and
the figures, raised before the allocation (so the limit stops it, not the OS).

Each case here is within every other limit (texels per image, triangles, pixels) and
over a budget set in the test, and each fails in well under a second, before the decoder,
the tessellator or the image buffers run.
"""

import math
import os
import time
import tracemalloc

import numpy as np
import pytest
from PIL import Image

import x3dtrace
from tests.conftest import SCENES, x3d
from x3dtrace import X3DError
from x3dtrace.model import memory
from x3dtrace.options import RenderOptions

MiB = 1 << 20


def write_scene(tmp_path, body: str):
    path = tmp_path / "scene.x3d"
    path.write_text(x3d(body))
    return path


def quick(fn):
    """``fn()``'s X3DError and the seconds it took to raise it."""
    start = time.perf_counter()
    with pytest.raises(X3DError) as info:
        fn()
    return info.value, time.perf_counter() - start


# -- textures: counted from the header, before decoding -------------------------------------------
def textured(tmp_path, size=(600, 400)):
    Image.new("RGB", size, (200, 30, 10)).save(tmp_path / "wall.png")
    return x3dtrace.load(write_scene(
        tmp_path, '<Shape><Appearance><Material/>\n<ImageTexture DEF="brick" url=\'"wall.png"\'/>'
                  '</Appearance><Box/></Shape>'))


def test_a_texture_over_the_budget_is_an_error_naming_file_and_node_before_decoding(
        tmp_path, monkeypatch):
    scene = textured(tmp_path)
    # 600 × 400 texels, far within the 8192² texel limit: decoded as float64 (up to 4
    # channels: 240,000 × 32 bytes = 7,680,000) and copied into its mip pyramid (600×400,
    # 300×200, 150×100, 75×50, 37×25, 18×12, 9×6, 4×3, 2×1, 1×1: 319,960 texels × 32 =
    # 10,238,720): 17,918,720 bytes at the peak, 17.1 MiB, over a 12 MiB budget.
    decoded = []
    from x3dtrace.textures import texture

    monkeypatch.setattr(texture, "read_image", lambda *a: decoded.append(a) or 1 / 0)
    error, seconds = quick(lambda: scene.render(16, 16, max_memory_bytes=12 * MiB))
    assert decoded == []                              # refused before a pixel was decoded
    text = str(error)
    assert text.startswith(f"{tmp_path / 'scene.x3d'}:2: ImageTexture 'brick'.url: "), text
    assert "texture wall.png (600x400) would take 17.1 MiB" in text
    assert "over the memory budget of 12 MiB" in text and "--max-memory" in text
    assert seconds < 1


def test_the_same_texture_renders_within_a_larger_budget(tmp_path):
    scene = textured(tmp_path)
    image = scene.render(16, 16, max_memory_bytes=40 * MiB)
    assert image.shape == (16, 16, 3) and np.isfinite(image).all()


def test_a_pixel_texture_is_counted_before_its_array_is_made(tmp_path):
    pixels = " ".join(["0xFF0000FF"] * (64 * 64))
    scene = x3dtrace.load(write_scene(
        tmp_path, f'<Shape><Appearance><PixelTexture image="64 64 4 {pixels}"/></Appearance>'
                  '<Box/></Shape>'))
    # 64 × 64 × 4 channels × 8 bytes = 131,072, and its pyramid, 5,461 texels × 32 =
    # 174,752: 305,824 bytes, 299 KiB.
    error, _ = quick(lambda: scene.render(8, 8, max_memory_bytes=300_000))
    assert "PixelTexture image 64x64×4 would take 299 KiB" in str(error)


# -- meshes: counted from the node's fields, before tessellating ----------------------------------
def grid_ifs(k: int) -> str:
    """An IndexedFaceSet of k × k quads (2k² triangles) named 'terrain'."""
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1))
    points = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], 1) / k
    v = lambda a, b: a * (k + 1) + b
    a, b = np.arange(k)[:, None], np.arange(k)[None, :]
    quads = np.stack([v(a, b), v(a, b + 1), v(a + 1, b + 1), v(a + 1, b),
                      np.full((k, k), -1)], -1).ravel()
    return ('<Shape><Appearance><Material/></Appearance>\n<IndexedFaceSet DEF="terrain" '
            f'coordIndex="{" ".join(map(str, quads))}"><Coordinate point="'
            f'{" ".join(f"{x:g}" for x in points.ravel())}"/></IndexedFaceSet></Shape>')


def test_a_mesh_over_the_budget_is_an_error_naming_the_node_before_tessellating(
        tmp_path, monkeypatch):
    scene = x3dtrace.load(write_scene(tmp_path, grid_ifs(100)))       # 20,000 triangles
    from x3dtrace.geometry import meshes

    built = []
    monkeypatch.setattr(meshes, "indexed_face_set", lambda *a, **k: built.append(a) or 1 / 0)
    # The image (16² pixels and 256 rays) takes about 0.26 MiB; the mesh, counted at 512
    # bytes a triangle (its local mesh, the world mesh and Embree's copy), 9.8 MiB.
    error, seconds = quick(lambda: scene.render(16, 16, max_memory_bytes=4 * MiB))
    assert built == []
    text = str(error)
    assert text.startswith(f"{tmp_path / 'scene.x3d'}:2: IndexedFaceSet 'terrain': "), text
    assert "its mesh of up to 20000 triangles would take" in text
    assert "over the memory budget of 4 MiB" in text
    assert seconds < 1


def test_a_tiny_extrusion_that_would_need_gigabytes_fails_in_milliseconds(tmp_path):
    """3,000 spine points × 3,000 cross-section points: 18 M triangles (within the 50 M
    limit) from 150 KB of text, about 8 GB built; over a 4 GiB budget."""
    n = 3000
    spine = " ".join(f"0 {k / n:.4f} 0" for k in range(n))
    angle = np.linspace(0, 2 * np.pi, n)
    cross = " ".join(f"{math.cos(t):.4f} {math.sin(t):.4f}" for t in angle)
    scene = x3dtrace.load(write_scene(
        tmp_path, f'<Shape>\n<Extrusion DEF="tube" spine="{spine}" crossSection="{cross}"/>'
                  '</Shape>'))
    error, seconds = quick(lambda: scene.render(16, 16, max_memory_bytes=4 << 30))
    assert "Extrusion 'tube': its mesh of up to 18006000 triangles would take" in str(error)
    assert seconds < 2


def test_the_instances_of_a_used_mesh_are_counted_each(tmp_path):
    """One sphere mesh, USEd 400 times: the world mesh holds 400 copies, and the budget
    counts more than the world mesh the frame built (Embree's copy comes on top), but not
    twice as much."""
    uses = "".join(f'<Transform translation="{k % 20} {k // 20} 0"><Shape USE="ball"/>'
                   "</Transform>" for k in range(1, 400))
    scene = x3dtrace.load(write_scene(
        tmp_path, '<Shape DEF="ball"><Sphere/></Shape>' + uses))
    with memory.budget(1 << 40) as budget:
        result = scene.render_result(16, 16, tessellation=64)
    world = result.frame.mesh
    assert world.n_triangles == 400 * 3968                  # 64 segments: 3,968 triangles
    built = sum(a.nbytes for a in (world.positions, world.triangles, world.normals,
                                   world.colors, world.texcoords, world.tri_shape)
                if a is not None)
    assert built < budget.by_kind()["meshes"] < 2 * built


# -- the image: its planes and tiles, before they are allocated ----------------------------------
def test_an_image_size_within_the_pixel_limit_but_over_the_budget_fails_at_once():
    scene = x3dtrace.load(SCENES / "cube.x3d")
    # 4000 × 3000 pixels: the colour, alpha and triangle planes alone are 12 M × 20 bytes
    # = 240 MB, over 100 MiB.
    error, seconds = quick(lambda: scene.render(4000, 3000, max_memory_bytes=100 * MiB))
    assert str(error).startswith("a 4000x3000 image at spp 1 (its planes and ")
    assert "over the memory budget of 100 MiB" in str(error)
    assert seconds < 0.5


def test_the_largest_image_needs_more_than_the_default_budget():
    """16384² is within MAX_PIXELS; its planes alone are 268 M × 20 bytes = 5.4 GB, more
    than the default budget of at most 4 GiB: refused before any of it is allocated."""
    scene = x3dtrace.load(SCENES / "cube.x3d")
    error, seconds = quick(lambda: scene.render(16384, 16384))
    assert str(error).startswith("a 16384x16384 image at spp 1")
    assert seconds < 0.5


def test_one_row_of_a_wide_image_at_high_spp_is_counted_as_a_tile():
    """A tile is at least one image row: 16384 × 1024 samples = 16.8 M rays in flight."""
    scene = x3dtrace.load(SCENES / "cube.x3d")
    error, _ = quick(lambda: scene.render(16384, 1, spp=1024, threads=1))
    assert "16777216 rays in flight" in str(error)


# -- the charges bound what is allocated ----------------------------------------------------------
def test_the_charges_bound_the_numpy_memory_a_render_takes(tmp_path):
    """Traced numpy allocations of a render (a texture, a 20k-triangle mesh with colours,
    spp 4) stay under what the budget counted for it."""
    Image.new("RGB", (256, 256), (10, 200, 30)).save(tmp_path / "wall.png")
    colors = " ".join(["0.2 0.4 0.6"] * (81 * 81))
    body = grid_ifs(80).replace("</IndexedFaceSet>", f'<Color color="{colors}"/>'
                                                     "</IndexedFaceSet>")
    body = body.replace("<Material/>", "<Material/><ImageTexture url='\"wall.png\"'/>")
    scene = x3dtrace.load(write_scene(tmp_path, '<Viewpoint position="0.5 0.5 2"/>' + body))
    scene.render(8, 8)                                  # kernels and Embree initialised
    fresh = x3dtrace.load(scene.path)
    tracemalloc.start()
    try:
        with memory.budget(1 << 40) as budget:
            fresh.render(160, 120, spp=4, threads=1)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert set(budget.by_kind()) == {"image", "textures", "meshes"}
    assert peak < budget.used, (peak, budget.items())


# -- the budget itself ----------------------------------------------------------------------------
def test_a_charge_replaces_its_keys_figure_and_a_refused_one_counts_nothing():
    budget = memory.MemoryBudget(1000)
    budget.charge(("texture", "a"), 300, "texture a")
    budget.charge(("texture", "a"), 400, "texture a")             # the same texture again
    budget.charge("image", 500, "the image")
    assert budget.used == 900
    with pytest.raises(X3DError, match=r"^mesh m would take 200 B beside the 900 B this "
                                       r"render needs already \(textures 400 B, image 500 B\), "
                                       r"over the memory budget of 1000 B"):
        budget.charge(("mesh", 1), 200, "mesh m")
    assert budget.used == 900


def test_a_budget_is_active_in_its_block_only_and_an_inner_one_shares_it():
    assert memory.current() is None
    memory.charge("image", 10 ** 18, "nothing")                  # no budget: not counted
    with memory.budget(100) as outer:
        with memory.budget(5) as inner:
            assert inner is outer and outer.limit == 100
            memory.charge("image", 60, "the image")
        assert outer.used == 60
    assert memory.current() is None


@pytest.mark.parametrize("limit", [0, -1, 1.5, True, "4G"])
def test_a_bad_limit_is_an_error(limit):
    with pytest.raises(X3DError, match="max_memory_bytes must be a whole number of bytes"):
        RenderOptions(max_memory_bytes=limit)


def test_the_default_is_the_smaller_of_4_gib_and_half_the_machine(monkeypatch, tmp_path):
    total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    monkeypatch.setattr(memory, "CGROUP_MEMORY_MAX", tmp_path / "absent")
    assert memory.default_max_memory() == min(4 << 30, total // 2)
    cgroup = tmp_path / "memory.max"
    cgroup.write_text("1073741824\n")                             # a container of 1 GiB
    monkeypatch.setattr(memory, "CGROUP_MEMORY_MAX", cgroup)
    assert memory.default_max_memory() == min(4 << 30, min(total, 1 << 30) // 2)
    cgroup.write_text("max\n")
    assert memory.default_max_memory() == min(4 << 30, total // 2)
    assert RenderOptions().max_memory_bytes == memory.DEFAULT_MAX_MEMORY_BYTES <= 4 << 30


def test_the_budget_changes_no_pixel_and_no_cache_key():
    base = RenderOptions()
    assert "max_memory_bytes" not in base.pixel_options()
    scene = x3dtrace.load(SCENES / "demo.x3d")
    a = scene.render(40, 30, spp=4)
    b = scene.render(40, 30, spp=4, max_memory_bytes=1 << 40)
    assert a.tobytes() == b.tobytes()
