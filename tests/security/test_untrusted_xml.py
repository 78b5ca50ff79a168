"""Untrusted XML: no external entity or DTD is read, entity expansion is refused,
nothing is fetched from the network, element nesting is bounded.

Each payload is the textbook form of the attack (OWASP "XML External Entity
Prevention Cheat Sheet"; the "billion laughs" of CVE-2003-1564).  What is
measured: the secret string written to a file in tmp_path never appears in any
field value, warning or error; a FIFO in place of the secret is never opened
(opening one blocks, so a load that tried would time out); a local HTTP server
receives no request; the billion-laughs document is refused in well under a
second with no measurable memory growth (ru_maxrss, in a subprocess).
"""

from __future__ import annotations

import http.server
import json
import os
import subprocess
import sys
import textwrap
import threading
import time
import warnings

import numpy as np
import pytest

import x3dtrace
from tests.conftest import ROOT, x3d
from x3dtrace import X3DError, X3DWarning

SECRET = "TOPSECRET-7f3a9c"


def everything_said(scene_or_exc, caught) -> str:
    """All text a load produced: every field value, every warning, the error."""
    parts = [str(w.message) for w in caught]
    if isinstance(scene_or_exc, BaseException):
        parts.append(str(scene_or_exc))
    else:
        for node in scene_or_exc.graph.walk():
            parts.extend(repr(v) for v in node.values.values())
    return "\n".join(parts)


def load_all(path):
    """(scene or exception, warnings) of loading ``path`` and rendering it at 8×8."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = x3dtrace.load(path)
            scene.render(8, 8)
            return scene, caught
        except X3DError as exc:
            return exc, caught


@pytest.fixture
def secret_files(tmp_path):
    (tmp_path / "secret.txt").write_text(SECRET)
    (tmp_path / "secret.dtd").write_text(f'<!ENTITY s "{SECRET}">')
    (tmp_path / "secret.ent").write_text(f'<!ENTITY s "{SECRET}">')
    return tmp_path


XXE_PAYLOADS = {
    "general entity, file URL": '<!DOCTYPE X3D [<!ENTITY s SYSTEM "file://{dir}/secret.txt">]>',
    "general entity, relative": '<!DOCTYPE X3D [<!ENTITY s SYSTEM "secret.txt">]>',
    "parameter entity": '<!DOCTYPE X3D [<!ENTITY % p SYSTEM "file://{dir}/secret.ent"> %p;]>',
    "external DTD": '<!DOCTYPE X3D SYSTEM "file://{dir}/secret.dtd">',
    "external DTD, relative": '<!DOCTYPE X3D SYSTEM "secret.dtd">',
    "public DTD": '<!DOCTYPE X3D PUBLIC "-//x//y" "secret.dtd">',
}


@pytest.mark.parametrize("kind", XXE_PAYLOADS)
def test_external_entities_and_dtds_are_not_read(secret_files, kind):
    doctype = XXE_PAYLOADS[kind].format(dir=secret_files)
    # The entity is used where a bad value is quoted back in the error (Box.size), in a
    # string field kept in the graph (WorldInfo.title) and in element content.
    body = ('<WorldInfo title="&s;"/><Shape><Box size="&s;"/></Shape>'
            '<WorldInfo><MetadataString value="&s;"/>&s;</WorldInfo>')
    path = secret_files / "scene.x3d"
    path.write_text(f'<?xml version="1.0"?>{doctype}<X3D version="3.3"><Scene>{body}'
                    "</Scene></X3D>")
    result, caught = load_all(path)
    assert SECRET not in everything_said(result, caught)
    if "entity" in kind:
        assert isinstance(result, X3DError) and "entity declarations are not allowed" in str(
            result)


def test_xinclude_is_not_processed(secret_files):
    path = secret_files / "scene.x3d"
    path.write_text('<X3D xmlns:xi="http://www.w3.org/2001/XInclude"><Scene>'
                    f'<xi:include href="file://{secret_files}/secret.txt" parse="text"/>'
                    "</Scene></X3D>")
    result, caught = load_all(path)
    assert not isinstance(result, BaseException)
    assert SECRET not in everything_said(result, caught)
    assert any("include" in str(w.message) and "unknown node" in str(w.message) for w in caught)


def test_no_external_resource_is_even_opened(tmp_path):
    """Every external reference points at a FIFO: opening one for reading blocks until
    a writer comes, so a loader that tried would hang; the subprocess must finish."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    docs = [
        f'<!DOCTYPE X3D SYSTEM "file://{fifo}">',
        '<!DOCTYPE X3D SYSTEM "fifo">',
        f'<!DOCTYPE X3D [<!ENTITY % p SYSTEM "file://{fifo}"> %p;]>',
        f'<!DOCTYPE X3D [<!ENTITY e SYSTEM "file://{fifo}">]>',
    ]
    for i, doctype in enumerate(docs):
        (tmp_path / f"s{i}.x3d").write_text(
            f'<?xml version="1.0"?>{doctype}<X3D><Scene><WorldInfo title="a"/></Scene></X3D>')
    code = textwrap.dedent(f"""
        import warnings, x3dtrace
        warnings.simplefilter("ignore")
        for i in range({len(docs)}):
            try:
                x3dtrace.load(r"{tmp_path}/s%d.x3d" % i)
            except x3dtrace.X3DError:
                pass
        print("done")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    assert out.stdout.strip() == "done", out.stderr


# -- entity expansion ---------------------------------------------------------------------

def billion_laughs(encoding: str = "UTF-8") -> bytes:
    """10 levels of 10 references: 10⁹ 'lol's (3 GB) if expanded."""
    entities = '<!ENTITY lol0 "lol">' + "".join(
        f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, 10))
    text = (f'<?xml version="1.0" encoding="{encoding}"?><!DOCTYPE X3D [{entities}]>'
            '<X3D><Scene><WorldInfo title="&lol9;"><MetadataString value="&lol9;"/>'
            "&lol9;</WorldInfo></Scene></X3D>")
    return text.encode("utf-16" if encoding == "UTF-16" else "ascii")


MEASURE = textwrap.dedent("""
    import json, resource, sys, time, x3dtrace
    data = open(sys.argv[1], "rb").read()
    x3dtrace.loads(b'<X3D><Scene><WorldInfo title="warm-up"/></Scene></X3D>')
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t = time.perf_counter()
    try:
        x3dtrace.loads(data)
        error = None
    except x3dtrace.X3DError as exc:
        error = str(exc)
    seconds = time.perf_counter() - t
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
    print(json.dumps({"seconds": seconds, "grown_kib": grown, "error": error}))
""")


@pytest.mark.parametrize("encoding", ["UTF-8", "UTF-16", "Shift_JIS"])
def test_billion_laughs_is_refused_fast_in_bounded_memory(tmp_path, encoding):
    """UTF-8/16: refused by the expat prolog check; Shift_JIS (a codec expat lacks):
    by libxml2's amplification limit, which is kept on for files expat cannot check."""
    path = tmp_path / "lol.x3d"
    path.write_bytes(billion_laughs(encoding))
    out = subprocess.run([sys.executable, "-c", MEASURE, str(path)], capture_output=True,
                         text=True, timeout=60, cwd=ROOT)
    result = json.loads(out.stdout)
    assert result["error"] and "entity declarations are not allowed" in result["error"]
    assert result["seconds"] < 0.5, result
    assert result["grown_kib"] < 20_000, result        # 3 GB if it had expanded


# -- no network -----------------------------------------------------------------------------

@pytest.fixture
def http_server():
    """A local HTTP server that records every request it gets."""
    requests = []

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 - the http.server API
            requests.append(self.path)
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b'<X3D><Scene><Shape><Box/></Shape></Scene></X3D>')

        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_port}", requests
    server.shutdown()
    server.server_close()


def test_doctype_with_http_system_id_parses_without_fetching(tmp_path, http_server):
    base, requests = http_server
    path = tmp_path / "scene.x3d"
    path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n'
                    f'<!DOCTYPE X3D PUBLIC "ISO//Web3D//DTD X3D 3.3//EN" "{base}/x3d-3.3.dtd">\n'
                    + x3d('<Shape><Box/></Shape>').split("?>", 1)[1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # not even a warning: this is normal
        scene = x3dtrace.load(path)
    assert [n.type_name for n in scene.graph.roots] == ["Shape"]
    time.sleep(0.05)
    assert requests == []


def test_the_standard_x3d_doctype_parses(tmp_path):
    """The DOCTYPE line X3D-Edit and the Web3D examples write (network off here)."""
    path = tmp_path / "scene.x3d"
    path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<!DOCTYPE X3D PUBLIC "ISO//Web3D//'
                    'DTD X3D 3.3//EN" "https://www.web3d.org/specifications/x3d-3.3.dtd">\n'
                    '<X3D profile="Immersive" version="3.3"><Scene><Shape><Box/></Shape>'
                    "</Scene></X3D>")
    assert len(x3dtrace.load(path).graph.roots) == 1


@pytest.mark.parametrize("node", ["Inline", "ImageTexture"])
def test_http_urls_give_a_warning_and_are_not_fetched(tmp_path, http_server, node):
    base, requests = http_server
    element = (f'<Inline url=\'"{base}/a.x3d"\'/>' if node == "Inline" else
               f'<Shape><Appearance><ImageTexture url=\'"{base}/a.png"\'/></Appearance>'
               "<Box/></Shape>")
    path = tmp_path / "scene.x3d"
    path.write_text(x3d(element))
    with pytest.warns(X3DWarning, match=r"is not fetched \(x3dtrace never uses the network\)"):
        image = x3dtrace.load(path).render(8, 8)
    assert np.all(np.isfinite(image))
    time.sleep(0.05)
    assert requests == []


# -- nesting ------------------------------------------------------------------------------------

def test_deep_nesting_is_an_x3derror_not_a_recursion_error():
    deep = "<Group>" * 2000 + "</Group>" * 2000
    t = time.perf_counter()
    with pytest.raises(X3DError, match=r"nest deeper than 256"):
        x3dtrace.loads(x3d(deep))
    assert time.perf_counter() - t < 2.0


def test_nesting_at_the_limit_loads_and_renders():
    depth = 250
    scene = x3dtrace.loads(x3d("<Transform>" * depth + "<Shape><Box/></Shape>"
                               + "</Transform>" * depth))
    assert np.all(np.isfinite(scene.render(8, 8)))
