"""H-Anim (ISO/IEC 19774) humanoids: joints and sites transform like Transform, segments
group, the humanoid draws its skeleton and its skin.  Reference: the same geometry
written with plain Transforms renders identically."""

import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d

VIEW = '<Viewpoint position="0 1 6"/>'
BOX = '<Shape><Appearance><Material diffuseColor="0.8 0.3 0.2"/></Appearance><Box size="0.3 1 0.3"/></Shape>'
SKIN = ('<Shape containerField="skin"><Appearance><Material diffuseColor="0.2 0.8 0.2"/>'
        '</Appearance><Sphere radius="0.2"/></Shape>')


def humanoid(rotation="0 0 1 0.6", with_skin=False):
    return x3d(VIEW +
               '<HAnimHumanoid DEF="H" name="h" translation="0.5 0 0" version="2.0">'
               '<HAnimJoint DEF="hanim_l_shoulder" containerField="skeleton" name="l_shoulder" '
               f'center="0 1.5 0" rotation="{rotation}">'
               '<HAnimSegment name="l_upperarm"><Transform translation="0 1 0">' + BOX +
               '</Transform></HAnimSegment>'
               '<HAnimSite name="l_hand_tip" translation="0 0.4 0">' + BOX + '</HAnimSite>'
               '</HAnimJoint>'
               '<HAnimJoint USE="hanim_l_shoulder" containerField="joints"/>'
               + (SKIN if with_skin else "") + '</HAnimHumanoid>', version="4.0")


def transforms(rotation="0 0 1 0.6", with_skin=False):
    skin = SKIN.replace(' containerField="skin"', '') if with_skin else ""
    return x3d(VIEW +
               '<Transform translation="0.5 0 0">'
               f'<Transform center="0 1.5 0" rotation="{rotation}">'
               '<Group><Transform translation="0 1 0">' + BOX + '</Transform></Group>'
               '<Transform translation="0 0.4 0">' + BOX + '</Transform>'
               '</Transform>' + skin + '</Transform>', version="4.0")


@pytest.mark.parametrize("with_skin", [False, True])
def test_humanoid_renders_like_the_equivalent_transforms(with_skin):
    a = x3dtrace.loads(humanoid(with_skin=with_skin)).render(64, 48)
    b = x3dtrace.loads(transforms(with_skin=with_skin)).render(64, 48)
    assert_allclose(a, b, rtol=0, atol=0)
    assert a.max() > 0.1
    # The joints list (a USE of the skeleton's joint) draws nothing twice.
    assert x3dtrace.loads(humanoid()).render_result(64, 48).frame.mesh.n_triangles == 24


def test_animated_joint_moves_its_segment_and_warns_about_the_skin():
    anim = ('<TimeSensor DEF="T" cycleInterval="2" loop="true"/>'
            '<OrientationInterpolator DEF="R" key="0 1" keyValue="0 0 1 0 0 0 1 1.2"/>'
            '<ROUTE fromNode="T" fromField="fraction_changed" toNode="R" toField="set_fraction"/>'
            '<ROUTE fromNode="R" fromField="value_changed" toNode="hanim_l_shoulder" '
            'toField="set_rotation"/>')
    text = humanoid(rotation="0 0 1 0", with_skin=True).replace("</Scene>", anim + "</Scene>")
    with pytest.warns(x3dtrace.X3DWarning, match="skin is drawn in the bind pose"):
        scene = x3dtrace.loads(text)
    # At t = 1 the fraction is 0.5: the joint has turned by 0.6 rad.
    moved = scene.render(64, 48, time=1.0)
    expected = x3dtrace.loads(transforms(rotation="0 0 1 0.6", with_skin=True)).render(64, 48)
    assert_allclose(moved, expected, atol=1e-5)
