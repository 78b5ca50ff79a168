"""Derandomised fuzz of Script output: odd JavaScript values into every field type, and
node-field writes through SFNode fields.  Whatever a script sends, loading and
evaluating end in values or warnings (X3DWarning), never another exception; a frame
still renders without NaN.  (Found this way: a script making a Group its own child.)"""

import random
import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import x3d
from x3dtrace.animation.values import evaluate

VALUES = ["1", "NaN", "Infinity", "null", "undefined", "'abc'", "[]", "[1,2]", "[1,2,3]",
          "[1,2,3,4,5]", "{}", "{x:1}", "new SFVec3f(1,2,3)", "new SFRotation(0,1,0,1)",
          "[[1,2,3],[4,5,6]]", "function(){}", "Symbol('s')", "10n", "true", "'1 2 3'",
          "[NaN,1,2]", "[1e39,0,0]", "Browser", "new SFImage(1,1,3,[255])", "-0", "g", "[g, g]"]
TYPES = ["SFFloat", "SFInt32", "SFBool", "SFString", "SFVec3f", "SFRotation", "SFColor",
         "MFFloat", "MFVec3f", "MFString", "SFTime", "MFRotation", "SFNode", "MFNode", "SFImage"]
WRITES = ["g.children = {v};", "g.children.push({v});", "g.bboxCenter = {v};", "g.nothing = {v};",
          "g[{v}] = 1;", "delete g.children;", "out = JSON.stringify(g);"]


def cases(n, seed):
    rng = random.Random(seed)
    for _ in range(n):
        ftype, value = rng.choice(TYPES), rng.choice(VALUES)
        write = rng.choice(WRITES).format(v=rng.choice(VALUES))
        yield ftype, f"out = {value}; {write}"


@pytest.mark.parametrize("ftype, code", list(cases(120, 11)))
def test_script_output_never_escapes_as_an_exception(ftype, code):
    text = x3d('<Transform DEF="T"/><Group DEF="G"><Shape><Box/></Shape></Group>'
               '<Script DEF="S" directOutput="true">'
               f'<field name="out" type="{ftype}" accessType="outputOnly"/>'
               '<field name="g" type="SFNode" accessType="initializeOnly"><Group USE="G"/></field>'
               f'<![CDATA[ecmascript:\nfunction initialize() {{ {code} }}\n]]></Script>')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", x3dtrace.X3DWarning)
        scene = x3dtrace.loads(text)
        evaluate(scene.graph, 0.5)
        image = scene.render(8, 8, time=0.5)
    assert np.isfinite(image).all()
