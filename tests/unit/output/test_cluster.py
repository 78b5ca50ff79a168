"""Rendering on a dask.distributed cluster (x3dtrace.output.cluster): content keys, bundles,
LocalCluster runs equal to serial ones, a worker killed mid-sequence, the CLI.

Clusters are LocalClusters on 127.0.0.1 (two single-threaded worker processes),
closed by their context managers even when a test fails.  Images are tiny.
"""

import os
import signal
import sys
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.conftest import ROOT, x3d
from tests.unit.test_scene_files import EVERY_FILE, every_kind_scene
from x3dtrace import X3DError, X3DWarning, load
from x3dtrace.output.sequence import (
    FrameFiles,
    SequenceJob,
    frame_times,
    parse_output,
    render_sequence,
)

distributed = pytest.importorskip("distributed", reason="the cluster extra is not installed")

from x3dtrace.output import cluster

SPLINE = ROOT / "scenes" / "spline.x3d"
W, H = 64, 48


def job(scene=SPLINE, **kw):
    kw.setdefault("spp", 1)
    kw.setdefault("options", {"threads": 1})
    return SequenceJob(scene, W, H, **kw)


def pngs(folder):
    return {p.name: p.read_bytes() for p in sorted(Path(folder).glob("*.png"))}


def serial(tmp_path, job_, times, name="serial"):
    render_sequence(job_, times, FrameFiles(str(tmp_path / name / "f_%02d.png")))
    return pngs(tmp_path / name)


# -- a scene with an Inline file and textures ----------------------------------------------
def write_png(path, colour, size=(8, 8)):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", size, colour).save(path)


PART = x3d('<Transform translation="1.2 0 0"><Shape><Sphere radius="0.8"/><Appearance>'
           '<Material/><ImageTexture url=\'"../../outside/stone.png"\'/></Appearance></Shape>'
           '</Transform>'
           '<Transform translation="0 0 20"><Shape><Box/><Appearance><Material/>'  # unseen
           '<ImageTexture url=\'"nothere.png"\'/></Appearance></Shape></Transform>')
MAIN = x3d('<Viewpoint position="0 0 6"/>'
           '<TimeSensor DEF="clock" cycleInterval="2" loop="true"/>'
           '<PositionInterpolator DEF="move" key="0 1" keyValue="-2 0 0  0 0 0"/>'
           '<Transform DEF="box"><Shape><Box/><Appearance><Material/>'
           '<ImageTexture url=\'"missing.png" "textures/wood.png"\'/></Appearance></Shape>'
           '</Transform>'
           '<Inline url=\'"parts/part.x3d"\'/>'
           '<ROUTE fromNode="clock" fromField="fraction_changed" toNode="move" '
           'toField="set_fraction"/>'
           '<ROUTE fromNode="move" fromField="value_changed" toNode="box" '
           'toField="translation"/>')


def textured_scene(base: Path) -> Path:
    """base/project/scene/scene.x3d with textures/wood.png, parts/part.x3d, and
    base/project/outside/stone.png reached through allow_outside."""
    folder = base / "project" / "scene"
    (folder / "parts").mkdir(parents=True)
    (folder / "scene.x3d").write_text(MAIN)
    (folder / "parts" / "part.x3d").write_text(PART)
    write_png(folder / "textures" / "wood.png", (180, 120, 60))
    write_png(base / "project" / "outside" / "stone.png", (90, 90, 200))
    return folder / "scene.x3d"


def loaded(path, allow_outside=()):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", X3DWarning)
        return load(path, allow_outside=allow_outside)


def keys(path, allow_outside=(), **job_kw):
    """(content digest, key of frame 3) of the scene at ``path``."""
    bundle = cluster.scene_bundle(loaded(path, allow_outside), allow_outside)
    options = cluster.options_digest(job(path, **job_kw))
    return bundle.digest, cluster.frame_key(bundle.digest, 3, 0.125, options)


# -- content hash and keys (no cluster) ----------------------------------------------------
def test_the_bundle_is_the_scene_its_inline_files_and_textures(tmp_path):
    scene = textured_scene(tmp_path)
    outside = tmp_path / "project" / "outside"
    files = loaded(scene, [outside]).files()
    folder = scene.parent.resolve()
    assert files == sorted([scene.resolve(), folder / "parts" / "part.x3d",
                            folder / "textures" / "wood.png", outside.resolve() / "stone.png"])
    bundle = cluster.scene_bundle(loaded(scene, [outside]), [outside])
    assert bundle.root == str((tmp_path / "project").resolve())
    assert bundle.scene == "scene/scene.x3d"
    assert sorted(bundle.files) == ["outside/stone.png", "scene/parts/part.x3d",
                                    "scene/scene.x3d", "scene/textures/wood.png"]
    assert bundle.allow_outside == ("outside",)


def test_identical_inputs_give_identical_keys_wherever_they_are(tmp_path):
    a = textured_scene(tmp_path / "a")
    b = textured_scene(tmp_path / "b")
    outside = lambda p: [p.parents[1] / "outside"]  # noqa: E731
    assert keys(a, outside(a)) == keys(a, outside(a))
    assert keys(a, outside(a)) == keys(b, outside(b))        # a copy elsewhere: same key


def test_changing_a_texture_or_an_inline_file_changes_the_key(tmp_path):
    scene = textured_scene(tmp_path)
    outside = [tmp_path / "project" / "outside"]
    before = keys(scene, outside)
    write_png(scene.parent / "textures" / "wood.png", (181, 120, 60))
    after_texture = keys(scene, outside)
    assert after_texture[0] != before[0] and after_texture[1] != before[1]
    write_png(tmp_path / "project" / "outside" / "stone.png", (91, 90, 200))
    after_outside = keys(scene, outside)
    assert after_outside[0] != after_texture[0]
    part = scene.parent / "parts" / "part.x3d"
    part.write_text(PART.replace('radius="0.8"', 'radius="0.7"'))
    after_inline = keys(scene, outside)
    assert after_inline[0] != after_outside[0] and after_inline[1] != after_outside[1]


def test_an_unused_file_does_not_change_the_key(tmp_path):
    scene = textured_scene(tmp_path)
    before = keys(scene, [tmp_path / "project" / "outside"])
    write_png(scene.parent / "textures" / "unused.png", (1, 2, 3))
    assert keys(scene, [tmp_path / "project" / "outside"]) == before


def test_the_key_follows_the_options_the_frame_and_its_time():
    options = cluster.options_digest(job())
    assert cluster.options_digest(job(options={"threads": 4})) == options   # no pixel change
    assert cluster.options_digest(job(spp=4)) != options
    assert cluster.options_digest(job(alpha=True)) != options
    assert cluster.options_digest(job(options={"threads": 1, "shadows": "all"})) != options
    assert cluster.options_digest(job(), encode="array") != options
    key = cluster.frame_key("d" * 64, 3, 0.125, options)
    assert key.startswith("x3dtrace-frame-000003-")
    assert key == cluster.frame_key("d" * 64, 3, 0.125, options)
    assert key != cluster.frame_key("d" * 64, 4, 0.125, options)
    assert key != cluster.frame_key("d" * 64, 3, 0.25, options)
    assert key != cluster.frame_key("e" * 64, 3, 0.125, options)


def test_bundle_refuses_absolute_urls_but_shared_path_takes_them(tmp_path):
    write_png(tmp_path / "tex.png", (10, 20, 30))
    scene = tmp_path / "abs.x3d"
    scene.write_text(x3d(f'<Shape><Box/><Appearance><ImageTexture url=\'"{tmp_path}/tex.png"\'/>'
                         '</Appearance></Shape>'))
    with pytest.raises(X3DError, match="is absolute.*--shared-path"):
        cluster.scene_bundle(loaded(scene))
    bundle = cluster.scene_bundle(loaded(scene), check_layout=False)
    assert "tex.png" in bundle.files


def test_bundle_ships_exactly_what_the_scene_reads(tmp_path):
    """Script, ExternProto, MovieTexture and Background files too (not only Inline and
    ImageTexture), and nothing else (the unused image)."""
    main = every_kind_scene(tmp_path / "scene")
    scene = loaded(main)
    bundle = cluster.scene_bundle(scene)
    assert [Path(bundle.root, rel) for rel in sorted(bundle.files)] == scene.files()
    assert sorted(bundle.files) == sorted(EVERY_FILE)
    assert bundle.scene == "main.x3d"


@pytest.mark.parametrize("kind", ["Script", "ExternProto", "Background"])
def test_bundle_refuses_absolute_urls_of_every_reader(tmp_path, kind):
    main = every_kind_scene(tmp_path / "scene")
    folder = main.parent.resolve()
    text = main.read_text()
    old = {"Script": '"scripts/tint.js"', "ExternProto": '"lib/protos.x3d#Tile"',
           "Background": '"sky/front.png"'}[kind]
    main.write_text(text.replace(old, f'"{folder}/{old[1:]}'))
    with pytest.raises(X3DError, match=r"main\.x3d:1: .*[uU]rl: .* is absolute.*--shared-path"):
        cluster.scene_bundle(loaded(main))
    assert len(cluster.scene_bundle(loaded(main), check_layout=False).files) == len(EVERY_FILE)


def test_bundle_refuses_urls_through_a_symbolic_link(tmp_path):
    write_png(tmp_path / "real" / "tex.png", (10, 20, 30))
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "link").symlink_to(tmp_path / "real", target_is_directory=True)
    (folder / "s.x3d").write_text(x3d('<Shape><Box/><Appearance><ImageTexture '
                                      'url=\'"link/tex.png"\'/></Appearance></Shape>'))
    scene = loaded(folder / "s.x3d", [tmp_path / "real"])
    with pytest.raises(X3DError, match="symbolic link"):
        cluster.scene_bundle(scene, [tmp_path / "real"])


def test_materialise_keeps_the_layout_and_refuses_paths_out_of_its_folder(tmp_path):
    scene = textured_scene(tmp_path)
    bundle = cluster.scene_bundle(loaded(scene, [tmp_path / "project" / "outside"]),
                                  [tmp_path / "project" / "outside"])
    folder = cluster._materialise(bundle, str(tmp_path))
    assert (folder / "scene" / "parts" / "part.x3d").read_bytes() == \
        (scene.parent / "parts" / "part.x3d").read_bytes()
    for bad in ("../evil.png", "/etc/evil", "a/../../evil", "a//b", "./a"):
        files = {"s.x3d": b"x", bad: b"x"}
        evil = cluster.SceneBundle("/x", "s.x3d", files, (), cluster.content_digest(files,
                                                                                   "s.x3d"))
        with pytest.raises(X3DError, match="bad path"):
            cluster._materialise(evil, str(tmp_path))
    damaged = cluster.SceneBundle("/x", "s.x3d", {"s.x3d": b"x"}, (), "0" * 64)
    with pytest.raises(X3DError, match="damaged"):
        cluster._materialise(damaged, str(tmp_path))
    assert not (tmp_path / "evil.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("x3dtrace-")) == \
        [folder.name]                                          # failed copies removed


def worker_job(scene_path, digest, **kw):
    fields = dict(digest=digest, scene=str(scene_path), allow_outside=(), shared=True,
                  client_root=str(Path(scene_path).parent), width=16, height=12, spp=1,
                  options={"threads": 1}, alpha=False, encode="png",
                  version=__import__("x3dtrace").__version__)
    fields.update(kw)
    return cluster.ClusterJob(**fields)


def test_a_worker_refuses_other_files_at_the_shared_path_and_another_version():
    digest = cluster.scene_bundle(loaded(SPLINE)).digest
    result = cluster.render_frame(worker_job(SPLINE.resolve(), digest), 0, 0.0, None)
    assert result.error is None and result.data[:8] == b"\x89PNG\r\n\x1a\n"
    result = cluster.render_frame(worker_job(SPLINE.resolve(), "0" * 64), 0, 0.0, None)
    assert "different files" in result.error and result.data is None
    result = cluster.render_frame(worker_job(SPLINE.resolve(), digest, version="0.0.0"), 0,
                                  0.0, None)
    assert "install the same version" in result.error


def test_a_worker_process_loads_a_scene_once_for_all_its_frames_and_threads(tmp_path,
                                                                            monkeypatch):
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setattr(cluster, "_SCENES", cluster._Scenes())
    bundle = cluster.scene_bundle(loaded(SPLINE))
    spec = worker_job(bundle.scene, bundle.digest, shared=False, client_root=bundle.root)
    first = [cluster.render_frame(spec, k, k / 4, bundle) for k in range(4)]
    assert all(r.error is None for r in first) and len({r.data for r in first}) == 4
    assert cluster._scenes_loaded() == 1
    with ThreadPoolExecutor(1) as pool:                      # another thread: the same copy
        again = pool.submit(cluster.render_frame, spec, 1, 0.25, bundle).result()
    assert again.data == first[1].data and cluster._scenes_loaded() == 1
    folder = cluster._BUNDLES.acquire(bundle)
    try:
        with cluster._SCENES.checkout(spec, folder) as a, \
                cluster._SCENES.checkout(spec, folder) as b:    # two renders at once
            assert a is not b
        assert cluster._scenes_loaded() == 2
        with cluster._SCENES.checkout(spec, folder) as c:      # both copies kept
            assert c in (a, b)
    finally:
        cluster._BUNDLES.release(bundle.digest)
    assert cluster._scenes_loaded() == 2
    # other bytes are another scene, whatever the object or path they come from
    changed = tmp_path / "spline.x3d"
    changed.write_bytes(SPLINE.read_bytes() + b"\n<!-- changed -->\n")
    other = cluster.scene_bundle(loaded(changed))
    assert other.digest != bundle.digest
    cluster.render_frame(worker_job(other.scene, other.digest, shared=False,
                                    client_root=other.root), 0, 0.0, other)
    assert cluster._scenes_loaded() == 3
    cluster.render_frame(spec, 2, 0.5, cluster.scene_bundle(loaded(SPLINE)))   # a new object
    assert cluster._scenes_loaded() == 3


def test_signals_while_gathering_raise_at_safe_points_only():
    """SIGINT/SIGTERM only set a flag inside dask's client code; check() and the exit
    run the handler that was there (KeyboardInterrupt), which is then back in place."""
    import time

    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with cluster._DeferredSignals() as interrupts:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)                          # handled here: no exception yet
            interrupts.check()
            pytest.fail("check() did not raise")
    with pytest.raises(KeyboardInterrupt):
        with cluster._DeferredSignals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)                          # raised on the way out instead
    assert signal.getsignal(signal.SIGINT) is before


@pytest.mark.parametrize("text", ["local", "local:0", "local:x", "localhost", ""])
def test_bad_scheduler_values_are_one_line_errors(text):
    with pytest.raises(X3DError, match="local:N|address"):
        cluster.parse_scheduler(text)


def test_scheduler_values():
    assert cluster.parse_scheduler("local:3") == ("local", 3)
    assert cluster.parse_scheduler("tcp://10.0.0.5:8786") == ("remote", "tcp://10.0.0.5:8786")


def test_without_dask_the_error_says_how_to_install_it(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)        # import fails
    with pytest.raises(X3DError, match=r"pip install 'x3dtrace\[cluster\]'"):
        render_sequence(job(), [0.0], FrameFiles(str(tmp_path / "f_%d.png")),
                        scheduler="local:2")
    assert not (tmp_path / "f_0.png").exists()


def test_scheduler_excludes_jobs_and_shared_path_needs_it(tmp_path):
    output = FrameFiles(str(tmp_path / "f_%d.png"))
    with pytest.raises(X3DError, match="exclude"):
        render_sequence(job(), [0.0], output, jobs=2, scheduler="local:2")
    with pytest.raises(X3DError, match="needs a scheduler"):
        render_sequence(job(), [0.0], output, shared_path=True)


# -- on a LocalCluster ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    """One LocalCluster of 2 worker processes on 127.0.0.1 for the tests below."""
    with cluster.connect("local:2") as c:
        yield c


def listening(process):
    import psutil

    for p in [process] + process.children(recursive=True):
        connections = getattr(p, "net_connections", None) or p.connections   # psutil < 6
        for conn in connections(kind="inet"):
            if conn.status == psutil.CONN_LISTEN:
                yield p.pid, conn.laddr.ip


def test_local_cluster_listens_on_loopback_only_without_dashboard(client):
    import psutil

    info = client.scheduler_info()
    assert info["address"].startswith("tcp://127.0.0.1:")
    assert len(info["workers"]) == 2
    assert all(a.startswith("tcp://127.0.0.1:") for a in info["workers"])
    sockets = list(listening(psutil.Process()))
    assert sockets and {ip for _, ip in sockets} == {"127.0.0.1"}
    # the HTTP server dask always starts serves the health check only: no dashboard
    port = info["services"]["dashboard"]
    assert port != 8787
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=5) as r:
        assert r.read() == b"ok"
    for page in ("/status", "/info/main/workers.html", "/json/counts.json", "/metrics"):
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=5)


def test_local_cluster_frames_are_the_serial_bytes(tmp_path):
    """Acceptance 1: 6 frames of the seed spline scene at 64×48 on a fresh local:2."""
    times = frame_times(0.0, 24, 6)
    report = render_sequence(job(), times, FrameFiles(str(tmp_path / "dask" / "f_%02d.png")),
                             scheduler="local:2")
    assert report.rendered == 6 and report.skipped == 0
    assert report.timings["total"] > 0
    reference = serial(tmp_path, job(), times)
    assert len(reference) == 6
    assert pngs(tmp_path / "dask") == reference
    assert not list((tmp_path / "dask").glob(".*.part"))


def test_cluster_workers_keep_the_scene_between_frames_and_runs(tmp_path, client):
    scene = tmp_path / "spline.x3d"                     # content no other test renders
    scene.write_bytes(SPLINE.read_bytes() + b"\n<!-- only here -->\n")
    before = client.run(cluster._scenes_loaded)
    for run, start in enumerate((0.0, 0.01)):
        times = frame_times(start, 24, 8)
        render_sequence(job(scene), times,
                        FrameFiles(str(tmp_path / f"run{run}" / "f_%02d.png")), scheduler=client)
        assert pngs(tmp_path / f"run{run}") == serial(tmp_path, job(scene), times, f"s{run}")
    after = client.run(cluster._scenes_loaded)
    loads = [after[w] - before[w] for w in after]
    assert all(n in (0, 1) for n in loads) and sum(loads) >= 1      # once per worker at most


def test_bundle_and_shared_path_render_inline_files_and_textures(tmp_path, client):
    scene = textured_scene(tmp_path)
    outside = (str(tmp_path / "project" / "outside"),)
    times = frame_times(0.0, 4, 4)
    j = job(scene, allow_outside=outside)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", X3DWarning)
        render_sequence(j, times, FrameFiles(str(tmp_path / "bundle" / "f_%02d.png")),
                        scheduler=client)
    messages = [str(w.message) for w in caught if issubclass(w.category, X3DWarning)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", X3DWarning)
        render_sequence(j, times, FrameFiles(str(tmp_path / "shared" / "f_%02d.png")),
                        scheduler=client, shared_path=True)
        reference = serial(tmp_path, j, times)
    assert pngs(tmp_path / "bundle") == reference
    assert pngs(tmp_path / "shared") == reference
    # both textures are really seen (not the magenta checker of a missing file)
    with Image.open(tmp_path / "bundle" / "f_03.png") as im:
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    assert not np.any((pixels[:, 0] > 200) & (pixels[:, 1] < 40) & (pixels[:, 2] > 200))
    # the worker's warnings name the client's files, not the worker's private copy
    missing = [m for m in messages if "nothere.png" in m]
    assert len(missing) == 1                                   # once, not once per frame
    assert missing[0].startswith(str((scene.parent / "parts" / "part.x3d").resolve()))
    assert all("x3dtrace-scene-" not in m for m in messages)


def test_bundle_mode_renders_every_kind_of_file_as_a_local_render(tmp_path, client):
    """Acceptance 3: a scene with an Inline, an ExternProto, a Script .js file, image and
    movie textures and a Background panorama renders on local:2 workers from the bundle
    byte-identical to a local render (before, the workers lacked the .js, the movie and
    the panorama images)."""
    pytest.importorskip("imageio_ffmpeg", reason="MovieTexture needs the video extra")
    main = every_kind_scene(tmp_path / "scene")
    j = job(main)
    times = frame_times(0.0, 4, 3)
    render_sequence(j, times, FrameFiles(str(tmp_path / "bundle" / "f_%02d.png")),
                    scheduler=client)
    reference = serial(tmp_path, j, times)
    assert len(reference) == 3 and len(set(reference.values())) == 3     # it animates
    assert pngs(tmp_path / "bundle") == reference


def test_animation_file_and_resume_on_the_cluster(tmp_path, client):
    times = frame_times(0.0, 8, 4)
    render_sequence(job(), times, parse_output(tmp_path / "dask.apng"), fps=8,
                    scheduler=client)
    render_sequence(job(), times, parse_output(tmp_path / "serial.apng"), fps=8)
    assert (tmp_path / "dask.apng").read_bytes() == (tmp_path / "serial.apng").read_bytes()

    output = FrameFiles(str(tmp_path / "frames" / "f_%02d.png"))
    render_sequence(job(), times[:2], output, scheduler=client)
    first = pngs(tmp_path / "frames")
    report = render_sequence(job(), times, output, resume=True, scheduler=client)
    assert (report.rendered, report.skipped) == (2, 2)
    assert {k: v for k, v in pngs(tmp_path / "frames").items() if k in first} == first
    assert pngs(tmp_path / "frames") == serial(tmp_path, job(), times)


@pytest.mark.parametrize("suffix, bit_depth", [(".exr", None), (".tif", 16)])
def test_frame_files_of_other_formats_on_the_cluster_are_the_serial_bytes(tmp_path, client,
                                                                          suffix, bit_depth):
    """Workers encode the frame file themselves, metadata included (the client's scene
    path and options), so it is the file a serial run writes; --resume reads it back."""
    if suffix == ".exr":
        pytest.importorskip("OpenEXR")
    times = frame_times(0.0, 4, 3)
    j = job(bit_depth=bit_depth)
    render_sequence(j, times, FrameFiles(str(tmp_path / "dask" / f"f_%d{suffix}")),
                    scheduler=client)
    render_sequence(j, times, FrameFiles(str(tmp_path / "serial" / f"f_%d{suffix}")))
    for k in range(3):
        name = f"f_{k}{suffix}"
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes()
    report = render_sequence(j, times, FrameFiles(str(tmp_path / "dask" / f"f_%d{suffix}")),
                             resume=True, scheduler=client)
    assert (report.rendered, report.skipped) == (0, 3)
    report = render_sequence(job(spp=2, bit_depth=bit_depth), times,
                             FrameFiles(str(tmp_path / "dask" / f"f_%d{suffix}")),
                             resume=True, scheduler=client)
    assert (report.rendered, report.skipped) == (3, 0)


def test_a_scene_error_on_a_worker_is_one_x3derror(tmp_path, client):
    bad = job(options={"threads": 1, "viewpoint": "nowhere"})
    with pytest.raises(X3DError) as serial_error:
        render_sequence(bad, [0.0], FrameFiles(str(tmp_path / "s_%d.png")))
    with pytest.raises(X3DError) as cluster_error:
        render_sequence(bad, [0.0, 0.5], FrameFiles(str(tmp_path / "c_%d.png")),
                        scheduler=client)
    assert str(cluster_error.value) == str(serial_error.value)
    assert not list(tmp_path.glob("c_*"))


class KillAtFrame(distributed.WorkerPlugin):
    """Kill this worker's process (SIGKILL) when frame ``k`` starts executing, once:
    the marker file says it happened."""

    def __init__(self, marker: str, k: int):
        self.marker, self.prefix = marker, f"x3dtrace-frame-{k:06d}-"

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and str(key).startswith(self.prefix):
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)


def _workers(client) -> set:
    """The addresses of the workers the scheduler lists now (a fresh query)."""
    return set(client.scheduler_info()["workers"])


def _wait_until(condition, seconds: float, what: str):
    """Poll ``condition()`` until it returns a true value (returned), or fail naming
    ``what`` after ``seconds``: a deadline, never a fixed sleep."""
    import time

    deadline = time.monotonic() + seconds
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"{what} within {seconds:g} s"
        time.sleep(0.1)


#: Seconds a loaded machine may take to notice a dead worker and start its replacement
#: (a Python process importing dask, numpy and x3dtrace): far above the few seconds it
#: takes idle, so the test does not depend on the machine's load.
RECOVERY_S = 240


def test_a_worker_killed_mid_sequence_costs_nothing_but_time(tmp_path):
    """Acceptance 2: a worker dies by SIGKILL as frame 2 starts; its frames are run again
    (by the other worker or the one the nanny restarts) and the bytes are the serial ones.

    Nothing here depends on timing: the kill is triggered by the frame's own transition,
    and each later step waits for a condition (the dead worker gone from the scheduler's
    list, its replacement registered) with a deadline far above what a machine at load
    average 9 needs; dask's connect timeouts are raised as generously for this test."""
    import dask

    times = frame_times(0.0, 24, 8)
    marker = tmp_path / "killed"
    generous = {"distributed.comm.timeouts.connect": f"{RECOVERY_S}s",
                "distributed.comm.timeouts.tcp": f"{RECOVERY_S}s"}
    with dask.config.set(generous), cluster.connect("local:2") as c:
        c.register_plugin(KillAtFrame(str(marker), 2), name="kill-at-frame-2")
        _wait_until(lambda: len(_workers(c)) == 2, RECOVERY_S, "two workers registered")
        pid_of = {pid: address for address, pid in c.run(os.getpid).items()}
        report = render_sequence(job(), times, FrameFiles(str(tmp_path / "dask" / "f_%02d.png")),
                                 scheduler=c)
        assert marker.exists()
        killed = int(marker.read_text())
        assert killed in pid_of
        # It really died: the scheduler lets it go, and the nanny starts a new process.
        def replaced():
            now = _workers(c)
            return len(now) == 2 and pid_of[killed] not in now

        _wait_until(replaced, RECOVERY_S, "the killed worker replaced by a new one")
        assert killed not in set(c.run(os.getpid).values())
    assert report.rendered == 8
    assert pngs(tmp_path / "dask") == serial(tmp_path, job(), times)


def test_animate_cli_with_a_local_scheduler(tmp_path, capsys, monkeypatch):
    from x3dtrace import cli

    monkeypatch.setattr(signal, "signal", lambda *a: None)        # keep pytest's handlers
    out = tmp_path / "cli" / "f_%02d.png"
    rc = cli.main(["animate", str(SPLINE), "--size", f"{W}x{H}", "--spp", "1", "--fps", "4",
                   "--duration", "1", "--scheduler", "local:2", "-q", "-o", str(out)])
    assert rc == 0
    assert pngs(tmp_path / "cli") == serial(tmp_path, job(), frame_times(0.0, 4, 4))
    for args, message in [(["--scheduler", "local:2", "--jobs", "2"], "--jobs"),
                          (["--shared-path"], "--shared-path needs --scheduler"),
                          (["--scheduler", "local:zero"], "local:N")]:
        rc = cli.main(["animate", str(SPLINE), "--size", "8x6", "-q", "-o",
                       str(tmp_path / "x_%d.png"), *args])
        err = capsys.readouterr().err
        assert rc == 2 and message in err and len(err.strip().splitlines()) == 1


@pytest.fixture
def dask_cli_cluster(tmp_path):
    """``dask scheduler`` and one ``dask worker`` (2 threads) started as the README says,
    on 127.0.0.1; its scheduler address.  Both are stopped at the end, even on failure."""
    import json
    import subprocess
    import time

    dask_cli = Path(sys.executable).with_name("dask")
    if not dask_cli.exists():
        pytest.skip("the dask command is not installed beside this Python")
    address_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(dask_cli), "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--scheduler-file", str(address_file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 30
        while not address_file.exists() or not address_file.read_text().strip():
            assert time.monotonic() < deadline, "the dask scheduler did not start"
            assert procs[0].poll() is None, "the dask scheduler stopped"
            time.sleep(0.1)
        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen(
            [str(dask_cli), "worker", address, "--host", "127.0.0.1", "--nthreads", "2",
             "--no-dashboard", "--dashboard-address", "127.0.0.1:0"],
            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with distributed.Client(address, timeout=30, set_as_default=False) as c:
            c.wait_for_workers(1, timeout=30)
        yield address
    finally:
        for proc in reversed(procs):              # the worker first, then its scheduler
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def test_a_scheduler_address_with_a_threaded_worker(tmp_path, dask_cli_cluster):
    """`dask scheduler` + `dask worker tcp://…` (two threads: two frames at once in one
    process); the bundle reaches the worker, the bytes are the serial ones."""
    scene = textured_scene(tmp_path)
    j = job(scene, allow_outside=(str(tmp_path / "project" / "outside"),))
    times = frame_times(0.0, 4, 6)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", X3DWarning)
        render_sequence(j, times, FrameFiles(str(tmp_path / "remote" / "f_%02d.png")),
                        scheduler=dask_cli_cluster)
    missing = [str(w.message) for w in caught if "nothere.png" in str(w.message)]
    assert len(missing) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", X3DWarning)
        assert pngs(tmp_path / "remote") == serial(tmp_path, j, times)


def test_an_unreachable_scheduler_is_a_one_line_error(tmp_path, monkeypatch):
    import socket

    with socket.socket() as s:                      # a free loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 2)
    address = f"tcp://127.0.0.1:{port}"
    with pytest.raises(X3DError, match=f"cannot reach the dask scheduler at {address}"):
        render_sequence(job(), [0.0], FrameFiles(str(tmp_path / "f_%d.png")), scheduler=address)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["TERM", "KILL"])
def test_a_killed_cluster_run_leaves_whole_frames_no_processes_and_resumes(tmp_path, sig,
                                                                          client):
    """``animate --scheduler local:2`` killed part-way: its workers go with it (none left in
    its session), every frame file is whole, and --resume finishes with the serial bytes."""
    import subprocess
    import time

    folder = tmp_path / "frames"
    args = ["--size", "64x48", "--spp", "16", "--fps", "6", "--frames", "24", "-q",
            "--scheduler", "local:2", "-o", str(folder / "f_%02d.png")]
    proc = subprocess.Popen([sys.executable, "-m", "x3dtrace.cli", "animate", str(SPLINE),
                             *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(list(folder.glob("*.png"))) < 2:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    for _ in range(200):                                  # the workers follow the client
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("processes of the killed run are still alive")
    done = sorted(folder.glob("*.png"))
    assert 2 <= len(done) < 24
    for path in done:
        with Image.open(path) as im:
            im.load()                                     # whole, readable PNGs
    times = frame_times(0.0, 6, 24)
    heavy = job(spp=16)
    report = render_sequence(heavy, times, FrameFiles(str(folder / "f_%02d.png")), resume=True,
                             scheduler=client)
    assert report.skipped == len(done) and report.rendered == 24 - len(done)
    assert pngs(folder) == serial(tmp_path, heavy, times)
