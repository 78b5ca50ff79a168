"""Light kinds are records (x3dtrace.frame.lights.LIGHT_KINDS), one per light node type:
every light node declared in model/nodes.py has one, and the flattened lights, their
factors, their shadow rays and the kernel ids all come from it."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.values import FieldValues
from x3dtrace.frame import lights
from x3dtrace.model import transforms as tf
from x3dtrace.model.errors import X3DError
from x3dtrace.model.nodes import REGISTRY
from x3dtrace.shading import kernels

LIGHT_NODES = sorted(name for name, node_type in REGISTRY.items() if "light" in node_type.roles)


def test_every_light_node_type_has_a_kind():
    assert LIGHT_NODES == sorted(lights.LIGHT_KINDS)
    for name, kind in lights.LIGHT_KINDS.items():
        assert kind.node_type == name
        assert "light" in REGISTRY[name].roles


def test_kind_names_and_kernel_ids_are_unique():
    kinds = list(lights.LIGHT_KINDS.values())
    assert len({k.name for k in kinds}) == len(kinds)
    assert len({k.kernel_id for k in kinds}) == len(kinds)
    assert kernels._DIRECTIONAL == lights.LIGHT_KINDS["DirectionalLight"].kernel_id
    assert kernels._SPOT == lights.LIGHT_KINDS["SpotLight"].kernel_id
    assert kernels.POINT == lights.LIGHT_KINDS["PointLight"].kernel_id


def _light_node(body):
    return x3dtrace.loads(x3d(body)).graph.roots[0]


@pytest.mark.parametrize("body, name", [
    ('<DirectionalLight direction="0 -1 0"/>', "directional"),
    ('<PointLight location="1 2 3"/>', "point"),
    ('<SpotLight location="1 2 3" direction="0 -1 0"/>', "spot"),
])
def test_from_node_builds_its_kind(body, name):
    node = _light_node(body)
    world = tf.translation_matrix(np.array([0.0, 1.0, 0.0]))
    light = lights.light_from_node(node, FieldValues(), world)
    assert light.kind == name and lights.kind_of(light) is lights.LIGHT_KINDS[node.type_name]
    if name != "point":
        assert_allclose(light.direction, [0, -1, 0])
    if name != "directional":
        assert_allclose(light.location, [1, 3, 3])
    else:
        assert light.radius == math.inf


def test_headlight_is_directional():
    light = lights.headlight(np.array([0.0, 0.0, -1.0]))
    assert lights.kind_of(light).node_type == "DirectionalLight"
    assert not light.shadows and light.label == "headlight"


@pytest.mark.parametrize("body, field", [
    ('<PointLight radius="-1"/>', "radius"),
    ('<SpotLight intensity="-1"/>', "intensity"),
])
def test_from_node_rejects_bad_values(body, field):
    with pytest.raises(X3DError) as err:
        lights.light_from_node(_light_node(body), FieldValues(), tf.IDENTITY)
    assert err.value.field == field


def test_factors_and_shadow_rays_per_kind():
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -4.0], [3.0, 0.0, 0.0]])
    values = FieldValues()
    directional = lights.light_from_node(
        _light_node('<DirectionalLight direction="0 0 -1"/>'), values, tf.IDENTITY)
    L, factor = lights.light_factors(directional, points)
    assert_allclose(L, np.broadcast_to([0, 0, 1], (3, 3)))
    assert_allclose(factor, 1.0)
    d, dist = lights.toward_light(directional, points)
    assert_allclose(d, np.broadcast_to([0, 0, 1], (3, 3))) and np.all(np.isinf(dist))

    point = lights.light_from_node(
        _light_node('<PointLight location="0 0 1" attenuation="0 1 0" radius="4"/>'),
        values, tf.IDENTITY)
    L, factor = lights.light_factors(point, points)
    assert_allclose(L[0], [0, 0, 1])
    assert_allclose(factor, [1.0, 0.0, 1 / math.sqrt(10)])     # 1/max(dL, 1); beyond radius 0
    d, dist = lights.toward_light(point, points)
    assert_allclose(dist, [1.0, 5.0, math.sqrt(10)])

    spot = lights.light_from_node(
        _light_node('<SpotLight location="0 0 1" direction="0 0 -1" beamWidth="0.1" '
                    'cutOffAngle="0.5"/>'), values, tf.IDENTITY)
    _, factor = lights.light_factors(spot, points)
    assert factor[0] == 1.0 and factor[2] == 0.0       # on the axis; outside the cone
