"""The warnings and errors a user gets for bad values in the nodes added for real-world
coverage: each names the file:line, node and field."""

import pytest

import x3dtrace
from tests.conftest import x3d
from tests.features.test_textures import quad_scene

BOX = '<Shape><Appearance><Material/></Appearance><Box/></Shape>'


def render(body, version="4.0"):
    return x3dtrace.loads(x3d(body, version=version)).render(8, 8)


def test_clip_plane_with_a_zero_normal():
    with pytest.warns(x3dtrace.X3DWarning,
                      match=r"<string>:1: ClipPlane\.plane: a plane with a zero normal"):
        render(f'<ClipPlane plane="0 0 0 1"/>{BOX}')


def test_local_fog_with_a_negative_range():
    with pytest.raises(x3dtrace.X3DError,
                       match=r"<string>:1: LocalFog\.visibilityRange: must be ≥ 0, got -1"):
        render(f'<Group><LocalFog visibilityRange="-1"/>{BOX}</Group>')


@pytest.mark.parametrize("mode, message", [
    ("SPIRAL", r"TextureProperties\.boundaryModeS: unknown boundary mode 'SPIRAL'; REPEAT"),
    ("MIRRORED_REPEAT", r"TextureProperties\.boundaryModeS: MIRRORED_REPEAT is drawn clamped")])
def test_texture_properties_boundary_modes(mode, message):
    tex = (f'<PixelTexture image="1 1 1 0xFF"><TextureProperties boundaryModeS="{mode}"/>'
           '</PixelTexture>')
    with pytest.warns(x3dtrace.X3DWarning, match=message):
        x3dtrace.loads(quad_scene(tex)).render(8, 8)


def test_dashed_line_type_is_drawn_solid_with_a_warning():
    line = ('<Shape><Appearance><Material emissiveColor="1 1 1"/><LineProperties linetype="2"/>'
            '</Appearance><IndexedLineSet coordIndex="0 1 -1"><Coordinate point="-1 0 0 1 0 0"/>'
            '</IndexedLineSet></Shape>')
    with pytest.warns(x3dtrace.X3DWarning, match=r"LineProperties\.linetype: line types other "
                                                 r"than 1 \(solid\) are drawn solid"):
        render(line)


def test_back_material_of_another_type_is_named():
    app = ('<Material/><UnlitMaterial containerField="backMaterial"/>')
    with pytest.warns(x3dtrace.X3DWarning, match=r"UnlitMaterial: a UnlitMaterial backMaterial "
                                                 r"is not drawn"):
        render(f'<Shape><Appearance>{app}</Appearance><Box solid="false"/></Shape>')


def test_script_file_larger_than_the_limit(tmp_path):
    (tmp_path / "big.js").write_text("// " + "x" * 2000)
    text = x3d('<Script DEF="S" url=\'"big.js"\'/>')
    with pytest.raises(x3dtrace.X3DError, match=r"Script 'S'\.url: script file 'big\.js' is "
                                                r"larger than 1000 bytes"):
        x3dtrace.loads(text, base_dir=tmp_path, max_file_bytes=1000)
