"""Bounded expansion: the scene's instantiated size (every USE, Inline and prototype
instance counted as the copy rendering walks) is counted while it grows, and crossing
``max_nodes`` is an error naming the node, long before the expansion could hang."""

import time

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace import X3DError
from x3dtrace.loader.xml import LoadOptions


def doubling(levels):
    """Each Group USEs the previous one twice (2 KB for 40 levels: 2⁴⁰ copies)."""
    return x3d('<Group DEF="G0"><Shape><Box/></Shape></Group>' + "".join(
        f'<Group DEF="G{i}"><Group USE="G{i - 1}"/><Group USE="G{i - 1}"/></Group>'
        for i in range(1, levels + 1)))


def expanded_size(levels):
    """The instantiated size of :func:`doubling`, as rendering walks it: G0 is 3 nodes
    (Group, Shape, Box), Gi one Group and two copies of G(i-1); every Gi is a root."""
    sizes = [3]
    for _ in range(levels):
        sizes.append(1 + 2 * sizes[-1])
    return sum(sizes)


def test_a_doubling_def_use_graph_fails_fast_naming_the_use(tmp_path):
    path = tmp_path / "double.x3d"
    path.write_text(doubling(40))
    assert path.stat().st_size < 2600
    start = time.perf_counter()
    limit = LoadOptions().max_nodes
    with pytest.raises(X3DError, match=rf"double\.x3d:1: Group USE 'G\d+': the scene expands "
                                       rf"to more than {limit} nodes"):
        x3dtrace.load(path)
    assert time.perf_counter() - start < 2


def test_the_count_is_the_instantiated_size_exactly(tmp_path):
    path = tmp_path / "double.x3d"
    path.write_text(doubling(10))
    total = expanded_size(10)                      # 6141
    x3dtrace.load(path, max_nodes=total)
    with pytest.raises(X3DError, match=rf"more than {total - 1} nodes"):
        x3dtrace.load(path, max_nodes=total - 1)


def test_a_raised_limit_lets_a_big_expansion_load(tmp_path):
    path = tmp_path / "double.x3d"
    path.write_text(doubling(17))
    with pytest.raises(X3DError, match="expands to more than"):
        x3dtrace.load(path)
    assert expanded_size(17) > LoadOptions().max_nodes
    x3dtrace.load(path, max_nodes=expanded_size(17))


def write_fanout(folder, levels, width, dynamic=False):
    """f0 Inlines f1 ``width`` times, f1 Inlines f2 ``width`` times, …: widthˡᵉᵛᵉˡˢ copies
    of the last file.  ``dynamic``: each file also holds a ROUTE (its own events)."""
    extra = ('<TimeSensor DEF="T"/><ScalarInterpolator DEF="S" key="0 1" keyValue="0 1"/>'
             '<ROUTE fromNode="T" fromField="fraction_changed" toNode="S" '
             'toField="set_fraction"/>') if dynamic else ""
    for k in range(levels + 1):
        body = "".join(f'<Inline url="f{k + 1}.x3d"/>' for _ in range(width)) if k < levels \
            else "<Shape><Box/></Shape>"
        (folder / f"f{k}.x3d").write_text(x3d(extra + body))
    return folder / "f0.x3d"


def test_a_fan_out_of_small_inlines_fails_fast(tmp_path):
    path = write_fanout(tmp_path, 15, 10)             # 10¹⁵ copies of f15
    start = time.perf_counter()
    with pytest.raises(X3DError, match=r"f\d+\.x3d:1: Inline: the scene expands to more than"):
        x3dtrace.load(path)
    assert time.perf_counter() - start < 2


def test_a_fan_out_with_events_of_its_own_is_counted_too(tmp_path):
    path = write_fanout(tmp_path, 15, 10, dynamic=True)
    start = time.perf_counter()
    with pytest.raises(X3DError, match=r"the scene expands to more than 3000 nodes"):
        x3dtrace.load(path, max_nodes=3000)
    assert time.perf_counter() - start < 2
    scene = x3dtrace.load(write_fanout(tmp_path, 2, 3, dynamic=True))
    # Every copy keeps its own events: 1 + 3 + 9 files, one ROUTE each.
    assert len(scene.graph.routes) == 13


def test_an_inline_file_loaded_twice_renders_as_a_use_would(tmp_path):
    (tmp_path / "part.x3d").write_text(x3d(
        '<Shape><Appearance><Material diffuseColor="1 0 0"/></Appearance><Box/></Shape>'))
    view = '<Viewpoint position="0 0 12"/>'
    inlined = tmp_path / "inlined.x3d"
    inlined.write_text(x3d(view + '<Transform translation="-2 0 0"><Inline url="part.x3d"/>'
                           '</Transform><Transform translation="2 0 0"><Inline url="part.x3d"/>'
                           '</Transform>'))
    used = tmp_path / "used.x3d"
    used.write_text(x3d(view + '<Transform translation="-2 0 0"><Shape DEF="P"><Appearance>'
                        '<Material diffuseColor="1 0 0"/></Appearance><Box/></Shape></Transform>'
                        '<Transform translation="2 0 0"><Shape USE="P"/></Transform>'))
    a, b = x3dtrace.load(inlined), x3dtrace.load(used)
    np.testing.assert_array_equal(a.render(48, 24), b.render(48, 24))
    left, right = (t.values["children"][0] for t in a.graph.roots[1:])
    assert left.values["children"][0] is right.values["children"][0]   # shared, not rebuilt


def test_prototype_fields_connected_twice_count_twice(tmp_path):
    proto = ('<ProtoDeclare name="P"><ProtoInterface><field name="c" type="MFNode" '
             'accessType="initializeOnly"/></ProtoInterface><ProtoBody><Group>'
             '<Group><IS><connect nodeField="children" protoField="c"/></IS></Group>'
             '<Group><IS><connect nodeField="children" protoField="c"/></IS></Group>'
             '</Group></ProtoBody></ProtoDeclare>')
    chain = ('<ProtoInstance name="P" DEF="A0"><fieldValue name="c"><Shape><Box/></Shape>'
             '</fieldValue></ProtoInstance>') + "".join(
        f'<ProtoInstance name="P" DEF="A{i}"><fieldValue name="c"><Group USE="A{i - 1}"/>'
        '</fieldValue></ProtoInstance>' for i in range(1, 40))
    path = tmp_path / "protos.x3d"
    path.write_text(x3d(proto + chain))
    start = time.perf_counter()
    with pytest.raises(X3DError, match=r"protos\.x3d:1: .*the scene expands to more than"):
        x3dtrace.load(path)
    assert time.perf_counter() - start < 2
