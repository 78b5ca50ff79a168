"""Render animation frames on a dask.distributed cluster (the ``cluster`` extra).

    render_sequence(job, times, output, scheduler="tcp://10.0.0.5:8786")   # a running cluster
    render_sequence(job, times, output, scheduler="local:2")   # 2 worker processes, loopback

Each frame is one dask task whose key is made of the scene's **content hash**
(the bytes of every file the scene reads, :meth:`x3dtrace.scene.Scene.files`: the
scene file, Inline, ExternProto and Script files as the loader recorded them,
texture, movie and Background images as rendering resolves them), the frame index and a
stable hash of the render options and frame time.  The same inputs give the
same key wherever the files are, so a task is idempotent: while its result is
held on the cluster, submitting it again (another client) reuses it, and a
changed texture, Inline or Script file gives new keys.

How the scene reaches the workers
---------------------------------
* **bundle** (default): the client reads those files into a :class:`SceneBundle`
  ``{relative path: bytes}`` (paths relative to the folder that holds them all)
  and submits it once, as a task of its own that every frame depends on; the
  scheduler keeps it, so a worker that dies with the only copy costs a
  re-send, not the render.  Each worker process writes it once into a private
  temporary folder with the same layout and loads the scene from there, so
  Inline and texture URLs resolve as they did on the client and the same
  path rules apply (the scene's folder, plus ``allow_outside`` folders mapped
  into the copy).  Needs relative URLs that do not pass through a symbolic
  link; an absolute URL is refused with a message naming it.
* **shared path** (``shared_path=True``): workers read the scene from the same
  absolute path (a shared file system).  Each worker hashes what it read and
  refuses to render if it differs from the client's files.

Each worker process loads a scene once and keeps it (:class:`_Scenes`), with the kernels
it imported, for every later frame of it, this run's or a later one's on the same
cluster: the cache is keyed by the content digest and the task's scene path and
allowed folders, never by an object's identity or a file's modification time.

Results come back as PNG bytes (frame files; the client writes them atomically)
or as 8-bit arrays (animation files).  A scene error in a frame is returned, not
raised, so it is reported once instead of retried; any other exception is
retried ``retries`` times, and a frame whose worker is lost is run again by the
scheduler.  The progress follows the futures as they complete.

Why one module of this size: it is the only importer of dask (the import contract
says so), and bundles, task keys, worker-side scene caching, warnings relayed from
workers and the client's signal handling are one protocol between client and
worker; split, each half would have to know the other's private format.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import queue
import shutil
import signal
import tempfile
import threading
import warnings
from pathlib import Path, PurePosixPath

from x3dtrace.model.errors import X3DError, X3DWarning
from x3dtrace.model.urls import is_under
from x3dtrace.output.metadata import options_digest

__all__ = ["ClusterJob", "FrameResult", "SceneBundle", "check_scheduler", "connect",
           "content_digest", "frame_key", "frame_results", "options_digest", "parse_scheduler",
           "render_frame", "scene_bundle", "RETRIES"]

#: Retries of a frame whose task raised (not a scene error, which is final).
RETRIES = 3
#: Seconds to wait for a remote scheduler before giving up.
CONNECT_TIMEOUT = 30
#: Bundles a worker process keeps materialised (least recently used are removed).
KEEP_BUNDLES = 4
#: Scenes (distinct content, path and options of loading) a worker process keeps loaded.
KEEP_SCENES = 2

INSTALL_HINT = "--scheduler needs dask.distributed: pip install 'x3dtrace[cluster]'"


def _distributed():
    """The ``distributed`` module, or X3DError with the one-line install hint."""
    try:
        import distributed
    except ImportError:
        raise X3DError(INSTALL_HINT) from None
    return distributed


def content_digest(files: dict, scene: str) -> str:
    """sha256 hex of a scene's content: ``files`` {relative posix path: bytes} and which
    of them is the scene.  The same bytes in the same layout give the same digest,
    wherever the folder is."""
    h = hashlib.sha256(b"x3dtrace-scene-1\0" + scene.encode() + b"\0")
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + hashlib.sha256(files[rel]).hexdigest().encode() + b"\0")
    return h.hexdigest()


@dataclasses.dataclass(frozen=True, eq=False)
class SceneBundle:
    """A scene and the files it reads, as bytes (what bundle mode ships to workers).

    root : the client folder holding every file (their deepest common folder)
    scene : the scene file, relative to root (posix)
    files : {relative posix path: bytes}
    allow_outside : the ``allow_outside`` folders relative to root ("" = root itself);
        folders holding none of the files are dropped
    digest : :func:`content_digest` of files and scene

    Workers use only ``scene`` and ``files`` (what the digest covers), so bundles
    of the same content submitted from different folders are interchangeable.
    """

    root: str
    scene: str
    files: dict
    allow_outside: tuple
    digest: str

    @property
    def nbytes(self) -> int:
        return sum(len(b) for b in self.files.values())


def _relative_roots(root: Path, allow_outside) -> tuple:
    out = []
    for folder in allow_outside:
        folder = Path(folder).resolve()
        if folder == root or is_under(root, folder):
            rel = ""                                    # the whole copy is allowed
        elif is_under(folder, root):
            rel = folder.relative_to(root).as_posix()
        else:
            continue                                    # holds none of the files
        if rel not in out:
            out.append(rel)
    return tuple(out)


def scene_bundle(scene, allow_outside=(), check_layout: bool = True) -> SceneBundle:
    """Read the scene's files (exactly :meth:`x3dtrace.scene.Scene.files`) into a
    :class:`SceneBundle`.

    check_layout : refuse (X3DError naming file:line, node and field) URLs that would not
        resolve to the same file in a copy of the folder: absolute URLs and URLs through
        a symbolic link (:meth:`x3dtrace.model.urls.FileRead.copy_problem`).
    """
    main = next((read.path for read in scene.graph.files if not read.url), None)
    if main is None:
        raise X3DError("a scene loaded from a string has no file to send to a cluster; "
                       "load it from a file")
    reads = scene.file_reads()
    if check_layout:
        for read in reads:
            why = read.copy_problem()
            if why is not None:
                raise X3DError(f"{read.url!r} {why}, so it cannot be sent to cluster workers "
                               "as a copy; use a relative URL or --shared-path", read.loc,
                               read.label, read.field)
    paths = scene.files(reads)
    root = Path(os.path.commonpath([str(p) for p in paths]))
    if root == main:                                    # a single file: its folder
        root = root.parent
    files = {}
    for path in paths:
        try:
            files[path.relative_to(root).as_posix()] = path.read_bytes()
        except OSError as exc:
            raise X3DError(f"cannot read {path}: {exc.strerror}") from None
    rel_scene = main.relative_to(root).as_posix()
    return SceneBundle(str(root), rel_scene, files, _relative_roots(root, allow_outside),
                       content_digest(files, rel_scene))


# -- task keys -----------------------------------------------------------------------------
def frame_key(content: str, k: int, t: float, options: str) -> str:
    """The dask key of frame k at time t: ``x3dtrace-frame-000012-<32 hex>``."""
    text = f"{content}|{options}|{int(k)}|{float(t)!r}"
    return f"x3dtrace-frame-{int(k):06d}-{hashlib.sha256(text.encode()).hexdigest()[:32]}"


# -- the worker side -----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ClusterJob:
    """What every frame task carries (small and picklable; the bundle travels apart).

    scene : the scene relative to the bundle (bundle mode) or its absolute path (shared)
    allow_outside : relative to the bundle (bundle mode) or absolute (shared)
    client_root : the client folder the bundle came from (messages name it, not the copy)
    encode : "file" (the bytes of the frame file ``output`` describes), "png" (8-bit
        PNG bytes, no metadata) or "array" ((h, w, 3|4) uint8)
    output : with "file", the frame files' (OutputSpec, metadata without the time)
    """

    digest: str
    scene: str
    allow_outside: tuple
    shared: bool
    client_root: str
    width: int
    height: int
    spp: int
    options: dict
    alpha: bool
    encode: str
    version: str
    output: tuple | None = None


@dataclasses.dataclass
class FrameResult:
    """A rendered frame as a task returns it: ``data`` is file bytes or a uint8 array;
    ``error`` the one-line scene error (then data is None)."""

    k: int
    time: float
    data: object
    timings: dict
    warnings: list
    error: str | None = None


class _Sink(threading.local):
    records: list | None = None


_SINK = _Sink()
_HOOK_LOCK = threading.Lock()


def _collect_warnings() -> None:
    """Route X3DWarnings to the calling thread's sink (:func:`_recording`).

    ``warnings.catch_warnings`` swaps process-wide state, which is unsafe when a worker
    renders frames in several threads; this hook keeps one list per thread.  Installed
    once per process (again if something replaced it); other warnings pass through.
    """
    with _HOOK_LOCK:
        if not getattr(warnings.showwarning, "x3dtrace_sink", False):
            previous = warnings.showwarning

            def show(message, category, filename, lineno, file=None, line=None):
                records = _SINK.records
                if records is not None and issubclass(category, X3DWarning):
                    records.append((category, str(message)))
                else:
                    previous(message, category, filename, lineno, file, line)

            show.x3dtrace_sink = True
            warnings.showwarning = show
        first = warnings.filters[0] if warnings.filters else None
        if not (first and first[0] == "always" and first[2] is X3DWarning):
            warnings.filterwarnings("always", category=X3DWarning)


@contextlib.contextmanager
def _recording(records: list):
    _SINK.records = records
    try:
        yield records
    finally:
        _SINK.records = None


class _Bundles:
    """Materialised bundles of this worker process: digest → private folder (LRU)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.folders: collections.OrderedDict = collections.OrderedDict()
        self.users: collections.Counter = collections.Counter()

    @staticmethod
    def _scratch() -> str | None:
        try:
            from distributed import get_worker
            return get_worker().local_directory    # removed when the worker closes
        except (ImportError, ValueError, AttributeError):
            return None

    def acquire(self, bundle: SceneBundle) -> Path:
        with self.lock:
            folder = self.folders.get(bundle.digest)
            if folder is None:
                folder = _materialise(bundle, self._scratch())
                self.folders[bundle.digest] = folder
            self.folders.move_to_end(bundle.digest)
            self.users[bundle.digest] += 1
            for digest in list(self.folders)[:-KEEP_BUNDLES]:
                if not self.users[digest]:
                    shutil.rmtree(self.folders.pop(digest), ignore_errors=True)
            return folder

    def release(self, digest: str) -> None:
        with self.lock:
            self.users[digest] -= 1

    def clear(self) -> None:
        with self.lock:
            for folder in self.folders.values():
                shutil.rmtree(folder, ignore_errors=True)
            self.folders.clear()


_BUNDLES = _Bundles()
atexit.register(_BUNDLES.clear)


def _materialise(bundle: SceneBundle, scratch: str | None) -> Path:
    """Write a bundle into a new private folder (same relative layout); its path.

    Each relative path is checked (no absolute path, no ``..``), so a bundle can only
    write inside its folder.
    """
    if content_digest(bundle.files, bundle.scene) != bundle.digest:
        raise X3DError("the scene bundle arrived damaged (its content hash differs)")
    root = Path(tempfile.mkdtemp(prefix="x3dtrace-scene-", dir=scratch)).resolve()
    try:
        for rel, data in bundle.files.items():
            pure = PurePosixPath(rel)                   # canonical, relative, inside
            if pure.as_posix() != rel or pure.is_absolute() or rel in ("", ".") or any(
                    p == ".." or "\0" in p or "\\" in p for p in pure.parts):
                raise X3DError(f"the scene bundle holds a bad path {rel!r}")
            parts = pure.parts
            target = root.joinpath(*parts)
            target.parent.mkdir(parents=True, exist_ok=True)
            with open(target, "xb") as fh:
                fh.write(data)
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)
        raise
    return root


class _Scenes:
    """The loaded scenes of this worker process, kept between frames and between runs.

    Keyed by what the task says about the scene, all of it immutable: the content
    digest (the bytes of every file, so a changed texture or Inline file is another
    key), the scene's path in the bundle, the allowed folders and the mode.  A Scene's
    caches are not shared between threads, so a render *checks out* an idle copy and
    returns it after; a second copy is loaded only while every copy is busy in another
    thread (a worker with several threads).  Copies of the KEEP_SCENES most recently used
    keys stay; a key whose bundle was written to a new folder (an evicted one) is
    reloaded from there.
    """

    def __init__(self):
        self.lock = threading.Lock()
        self.idle: collections.OrderedDict = collections.OrderedDict()   # key → [Scene]
        self.folders: dict = {}                                          # key → folder
        self.loads = 0                                  # scenes loaded by this process

    @staticmethod
    def key(job: ClusterJob) -> tuple:
        return (job.digest, job.scene, job.allow_outside, job.shared)

    @contextlib.contextmanager
    def checkout(self, job: ClusterJob, folder: Path | None):
        key = self.key(job)
        with self.lock:
            if self.folders.get(key, folder) != folder:
                self.idle.pop(key, None)                # its folder is gone: reload
            self.folders[key] = folder
            copies = self.idle.setdefault(key, [])
            self.idle.move_to_end(key)
            scene = copies.pop() if copies else None
            for old in list(self.idle)[:-KEEP_SCENES]:
                del self.idle[old]
                self.folders.pop(old, None)
        if scene is None:
            scene = _load_scene(job, folder)
            with self.lock:
                self.loads += 1
        try:
            yield scene
        finally:
            with self.lock:
                if self.folders.get(key) == folder and key in self.idle:
                    self.idle[key].append(scene)


_SCENES = _Scenes()


def _scenes_loaded() -> int:
    """Scenes this process loaded for frame tasks (``Client.run(_scenes_loaded)``)."""
    return _SCENES.loads


def _load_scene(job: ClusterJob, folder: Path | None):
    """Load ``job``'s scene from the bundle's ``folder`` (None: the shared path)."""
    from x3dtrace.scene import load

    if folder is None:
        path, allowed = Path(job.scene), job.allow_outside
    else:
        path = folder.joinpath(*PurePosixPath(job.scene).parts)
        allowed = tuple(str(folder.joinpath(*PurePosixPath(r).parts)) if r else str(folder)
                        for r in job.allow_outside)
    with _recording([]):                                # the client showed load warnings
        scene = load(path, allow_outside=allowed)
        if job.shared:
            seen = scene_bundle(scene, job.allow_outside, check_layout=False).digest
            if seen != job.digest:
                raise X3DError(f"this worker reads different files at {path} than the client "
                               "(--shared-path needs the same files at the same paths on "
                               "every worker)")
    return scene


def render_frame(job: ClusterJob, k: int, t: float, bundle: SceneBundle | None) -> FrameResult:
    """The frame task: render frame k at time t and encode it (runs on a worker)."""
    from x3dtrace._version import __version__
    from x3dtrace.output.image import encode, encode_still, to_8bit_image

    _collect_warnings()
    if job.version != __version__:
        return FrameResult(k, t, None, {}, [], f"a worker runs x3dtrace {__version__} and the "
                           f"client {job.version}: install the same version everywhere")
    folder = None
    records: list = []
    try:
        try:
            folder = _BUNDLES.acquire(bundle) if bundle is not None else None
            with _SCENES.checkout(job, folder) as scene, _recording(records):
                result = scene.render_result(job.width, job.height, spp=job.spp, time=t,
                                             **job.options)
        except X3DError as exc:                 # final: returned, so it is not retried
            return FrameResult(k, t, None, {}, [], _client_text(str(exc), folder, job))
        alpha = result.alpha if job.alpha else None
        if job.encode == "file":
            spec, meta = job.output
            data = encode_still(result.color, spec, alpha, {**meta, "time": float(t)})
        else:
            image = to_8bit_image(result.color, alpha)
            data = encode(image, ".png") if job.encode == "png" else image
        messages = [(c, _client_text(m, folder, job)) for c, m in records]
        return FrameResult(k, t, data, dict(result.timings), messages)
    finally:
        if folder is not None:
            _BUNDLES.release(bundle.digest)


def _client_text(message: str, folder: Path | None, job: ClusterJob) -> str:
    """A worker's message with its private copy's folder named as the client's folder."""
    return message if folder is None else message.replace(str(folder), job.client_root)


def _hold(bundle: SceneBundle) -> SceneBundle:
    """The bundle task: its value is the bundle (kept by the scheduler to recompute)."""
    return bundle


# -- the client side -----------------------------------------------------------------------
def parse_scheduler(text: str) -> tuple[str, object]:
    """("local", N) for ``local:N``, else ("remote", address); X3DError for a bad value."""
    text = str(text).strip()
    if text.lower().startswith("local"):
        _, _, count = text.partition(":")
        try:
            n = int(count)
        except ValueError:
            n = 0
        if n < 1 or text.lower()[:6] != "local:":
            raise X3DError(f"--scheduler {text!r}: use local:N (N worker processes on this "
                           "machine, N >= 1) or a scheduler address tcp://HOST:PORT")
        return "local", n
    if not text:
        raise X3DError("--scheduler needs an address: tcp://HOST:PORT or local:N")
    return "remote", text


def check_scheduler(scheduler) -> None:
    """X3DError now for a bad scheduler value or a missing dask.distributed."""
    if isinstance(scheduler, str):
        parse_scheduler(scheduler)
    _distributed()


def _local_cluster(distributed, n: int):
    """N single-threaded worker processes and their scheduler, listening on 127.0.0.1 only.

    No dashboard; the HTTP servers dask always starts (scheduler, workers) are bound to
    127.0.0.1 explicitly (left to itself, dask 2024.1 binds a worker's to every
    interface) on free ports, and serve only the health check.
    """
    import dask

    class LoopbackNanny(distributed.Nanny):
        def __init__(self, *args, **kwargs):
            kwargs.update(dashboard=False, dashboard_address="127.0.0.1:0")
            super().__init__(*args, **kwargs)

    with dask.config.set({"distributed.scheduler.http.routes": ["distributed.http.health"],
                          "distributed.worker.http.routes": ["distributed.http.health"]}):
        return distributed.LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            protocol="tcp://", scheduler_port=0, dashboard_address=None,
            worker_class=LoopbackNanny, silence_logs=logging.ERROR,
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})


@contextlib.contextmanager
def connect(scheduler):
    """A connected ``distributed.Client`` for ``scheduler``; closed (with the cluster it
    started) on exit, even after an error.

    scheduler : ``"local:N"`` (a LocalCluster of N single-threaded worker processes bound
        to 127.0.0.1, no dashboards), a scheduler address (``"tcp://HOST:PORT"``), or a
        ``distributed.Client`` (used as is and left open).
    """
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        yield scheduler
        return
    kind, value = parse_scheduler(scheduler)
    with contextlib.ExitStack() as stack:
        if kind == "local":
            cluster = _local_cluster(distributed, value)
            stack.callback(cluster.close)
            address = cluster
        else:
            address = value
        try:
            client = distributed.Client(address, timeout=CONNECT_TIMEOUT,
                                        set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise X3DError(f"cannot reach the dask scheduler at {value}: {exc}") from None
        stack.callback(client.close)
        yield client


class _DeferredSignals:
    """While gathering frames, run the Python SIGINT/SIGTERM handlers (which raise
    KeyboardInterrupt) at safe points instead of wherever the main thread is.

    A KeyboardInterrupt raised inside dask's client code can leave a lock its event-loop
    thread needs held, and then cancelling and closing hang.  Here a signal only sets a
    flag; :meth:`check` (called between frames, and every 0.2 s while waiting) and the
    exit run the original handler.  Handlers that are not Python functions (SIG_DFL,
    SIG_IGN) are left alone; so is everything outside the main thread.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __enter__(self):
        self.previous, self.caught = {}, None
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                handler = signal.getsignal(sig)
                if callable(handler):
                    self.previous[sig] = handler
                    signal.signal(sig, self._catch)
        return self

    def _catch(self, signum, frame):
        self.caught = signum

    def check(self) -> None:
        if self.caught is not None:
            signum, self.caught = self.caught, None
            self.previous[signum](signum, None)        # the CLI's and Python's raise here

    def __exit__(self, kind, value, tb):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        if kind is None or not issubclass(kind, KeyboardInterrupt):
            self.check()
        return False


def frame_results(job, items, scene, scheduler, *, shared_path: bool = False,
                  retries: int = RETRIES, output: tuple | None = None):
    """Render ``items`` [(k, t, path or None)] of a SequenceJob on a cluster; yield the
    frames (``x3dtrace.output.frames.RenderedFrame``) as they complete.

    A path: the file's bytes are written there atomically and the frame's image is None
    (``output``: (OutputSpec, metadata without the time) of the frame files, which the
    workers encode; None: 8-bit PNG without metadata); None: the frame carries its
    (h, w, 3|4) uint8 image.  Closing the generator cancels the frames not yet done and
    closes what :func:`connect` opened.
    """
    from x3dtrace._version import __version__
    from x3dtrace.output.frames import RenderedFrame
    from x3dtrace.output.image import atomic_write

    _distributed()
    if "resource_roots" in job.options:
        raise X3DError("resource_roots cannot be sent to cluster workers; use allow_outside")
    bundle = scene_bundle(scene, job.allow_outside, check_layout=not shared_path)
    files = all(path is not None for _, _, path in items)
    encode = ("file" if output is not None else "png") if files else "array"
    if shared_path:
        scene_path, allowed = str(Path(scene.graph.path).resolve()), tuple(
            str(Path(d).resolve()) for d in job.allow_outside)
    else:
        scene_path, allowed = bundle.scene, bundle.allow_outside
    spec = ClusterJob(bundle.digest, scene_path, allowed, shared_path, bundle.root, job.width,
                      job.height, job.spp, dict(job.options), bool(job.alpha), encode,
                      __version__, output if encode == "file" else None)
    options = options_digest(job, output[0].key if encode == "file" else encode)
    if encode == "file":                # the metadata is in the bytes (the client's path)
        text = json.dumps(output[1], sort_keys=True, default=repr)
        options = hashlib.sha256(f"{options}|{text}".encode()).hexdigest()
    paths = {k: path for k, _, path in items}
    with _DeferredSignals() as interrupts, connect(scheduler) as client:
        interrupts.check()
        futures, shipped = [], None
        try:
            if not shared_path:
                import dask

                # The bundle is embedded in the graph once, on purpose (the scheduler keeps
                # it to recompute a lost copy): no "large graph" warning for it.
                with dask.config.set({"distributed.admin.large-graph-warning-threshold":
                                      max(bundle.nbytes * 2, 10 << 20)}):
                    shipped = client.submit(_hold, bundle, key=f"x3dtrace-scene-{bundle.digest}",
                                            retries=retries)
            ks, ts = [k for k, _, _ in items], [t for _, t, _ in items]
            futures = client.map(render_frame, [spec] * len(items), ks, ts,
                                 [shipped] * len(items), retries=retries,
                                 key=[frame_key(bundle.digest, k, t, options)
                                      for k, t in zip(ks, ts)])
            arrived: queue.SimpleQueue = queue.SimpleQueue()   # futures, as they complete
            for future in futures:
                future.add_done_callback(arrived.put)
            for _ in futures:
                while True:
                    interrupts.check()
                    try:
                        future = arrived.get(timeout=0.2)
                        break
                    except queue.Empty:
                        pass
                result = _result(future)                     # a failure raises, one line
                future.release()
                if result.error is not None:
                    raise X3DError(result.error)
                path = paths[result.k]
                if path is not None:
                    atomic_write(path, lambda tmp, data=result.data: Path(tmp).write_bytes(data))
                    image = None
                else:
                    image = result.data
                yield RenderedFrame(result.k, result.time, image, result.timings, result.warnings)
        finally:
            pending = [f for f in futures if not f.done()]
            with contextlib.suppress(Exception):
                if pending:
                    client.cancel(pending)
                if shipped is not None:
                    shipped.release()


def _result(future) -> FrameResult:
    """The future's FrameResult; a failure on the cluster becomes a one-line X3DError."""
    try:
        return future.result()
    except X3DError:
        raise
    except ModuleNotFoundError as exc:
        raise X3DError(f"a dask worker cannot import {exc.name}: every worker needs x3dtrace "
                       "installed (the same version as this machine)") from None
    except Exception as exc:                    # KilledWorker, a worker's OSError, …
        raise X3DError(f"frame task {future.key} failed on the cluster: "
                       f"{type(exc).__name__}: {exc}") from None
