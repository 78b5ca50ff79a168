"""The x3dtrace pytest plugin: fixtures, reference renders and ``--x3d-update-refs``.

Installing x3dtrace registers it (the ``pytest11`` entry point ``x3dtrace``), so a
project's tests use it with no conftest.py (docs/testing.md has a worked example)::

    from x3dtrace.testing import assert_render_matches

    def test_lamp(x3d_scene):
        scene = x3d_scene("scenes/lamp.x3d")           # relative to this test file
        assert_render_matches(scene, "refs/lamp.png", tolerance=2)

Fixtures (factories; relative paths are relative to the requesting test's file):

* ``x3d_scene(path_or_text, **limits)`` → :class:`~x3dtrace.scene.Scene`
  (:func:`x3dtrace.load`, or :func:`x3dtrace.loads` for X3D text, whose URLs
  then resolve against the test's folder);
* ``x3d_render(scene, size=(640, 480), spp=1, time=0.0, **options)`` → (h, w, 3)
  float32 linear colour (:meth:`Scene.render`; ``scene`` a Scene, path or text);
* ``x3d_update_refs`` → bool, whether this run (re)writes reference images.

Options: ``--x3d-update-refs`` makes :func:`~x3dtrace.testing.assert_render_matches`
write each reference image from the render instead of comparing (an image whose
pixels are already right is left untouched); the test passes and the summary lists
the files written.  ``--x3d-results=DIR`` is where a failing comparison writes the
render and its heat map (default: ``x3d-results`` in pytest's base temporary folder).

pytest loads this module in every run of every project once x3dtrace is installed,
so it imports nothing heavy: numpy and the renderer load when a fixture or an
assertion is first used.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

__all__ = ["Session", "current_session"]


class Session:
    """The plugin's state for one pytest run (``config``): the option values, the running
    test's file, and the reference images written or left unchanged."""

    def __init__(self, config: pytest.Config):
        self.config = config
        self.update_refs = bool(config.getoption("x3d_update_refs"))
        results = config.getoption("x3d_results")
        self._results_dir = Path(results).resolve() if results else None
        self.test_path: Path | None = None          # the running test's file
        self.nodeid: str | None = None
        self._item = None
        self.written: list[str] = []
        self.unchanged: list[str] = []

    def record(self, status: str, path: Path) -> None:
        """Note a reference image ``written`` or ``unchanged`` by the running test (as a
        user property of its report, so the summary sees it from xdist workers too)."""
        if self._item is not None:
            self._item.user_properties.append((f"x3d_reference_{status}", str(path)))
        else:
            (self.written if status == "written" else self.unchanged).append(str(path))

    def results_dir(self) -> Path:
        if self._results_dir is None:
            factory = getattr(self.config, "_tmp_path_factory", None)
            if factory is not None:
                self._results_dir = factory.getbasetemp() / "x3d-results"
            else:                                                  # pragma: no cover
                import tempfile
                self._results_dir = Path(tempfile.mkdtemp(prefix="x3d-results-"))
        self._results_dir.mkdir(parents=True, exist_ok=True)
        return self._results_dir

    def result_paths(self, reference: Path) -> tuple[Path, Path]:
        """Where a failing render of ``reference`` and its heat map go: named after the
        test's node id and the reference's stem ([A-Za-z0-9._-] kept, the rest ``_``)."""
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_",
                      f"{self.nodeid or 'render'}-{reference.stem}").strip("_")
        folder = self.results_dir()
        return folder / f"{stem}.png", folder / f"{stem}-diff.png"


#: One Session per pytest run in progress (pytester nests runs in one process).
_SESSIONS: list[Session] = []
_SESSION_KEY = pytest.StashKey[Session]()


def current_session() -> Session | None:
    """The innermost running pytest's :class:`Session`, or None."""
    return _SESSIONS[-1] if _SESSIONS else None


# -- hooks ----------------------------------------------------------------------------------
def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("x3dtrace", "x3dtrace reference renders")
    group.addoption("--x3d-update-refs", action="store_true", default=False,
                    dest="x3d_update_refs",
                    help="write every reference image assert_render_matches compares with "
                         "from the render (unchanged pixels: file left alone) instead of "
                         "comparing")
    group.addoption("--x3d-results", metavar="DIR", default=None, dest="x3d_results",
                    help="folder for the render and heat map of a failing "
                         "assert_render_matches (default: x3d-results in pytest's base "
                         "temporary folder)")


def pytest_configure(config: pytest.Config) -> None:
    session = Session(config)
    config.stash[_SESSION_KEY] = session
    _SESSIONS.append(session)


def pytest_unconfigure(config: pytest.Config) -> None:
    session = config.stash.get(_SESSION_KEY, None)
    if session in _SESSIONS:
        _SESSIONS.remove(session)


def pytest_report_header(config: pytest.Config) -> str | None:
    if config.getoption("x3d_update_refs"):
        return ("x3dtrace: --x3d-update-refs: reference images are written from the renders, "
                "not compared")
    return None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem):
    session = item.config.stash.get(_SESSION_KEY, None)
    if session is None:                                            # pragma: no cover
        yield
        return
    session.test_path, session.nodeid, session._item = Path(item.path), item.nodeid, item
    try:
        yield
    finally:
        session.test_path = session.nodeid = session._item = None


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.when != "call" or not _SESSIONS:
        return
    session = _SESSIONS[-1]
    for key, value in report.user_properties:
        if key == "x3d_reference_written":
            session.written.append(value)
        elif key == "x3d_reference_unchanged":
            session.unchanged.append(value)


def pytest_terminal_summary(terminalreporter, exitstatus, config: pytest.Config) -> None:
    session = config.stash.get(_SESSION_KEY, None)
    if session is None or not (session.update_refs or session.written):
        return
    terminalreporter.write_sep("-", "x3dtrace reference images")
    root = Path(config.rootpath)
    for path in session.written:
        terminalreporter.write_line(f"written:   {_shown(path, root)}")
    terminalreporter.write_line(f"x3dtrace: {len(session.written)} reference image(s) "
                                f"written, {len(session.unchanged)} unchanged")


def _shown(path: str, root: Path) -> str:
    try:
        return os.path.relpath(path, root) if Path(path).is_relative_to(root) else path
    except ValueError:                                             # pragma: no cover
        return path


# -- fixtures -------------------------------------------------------------------------------
def _base(request: pytest.FixtureRequest) -> Path:
    return Path(request.path).parent


@pytest.fixture
def x3d_update_refs(request: pytest.FixtureRequest) -> bool:
    """Whether this run (re)writes reference images (``--x3d-update-refs``)."""
    return bool(request.config.getoption("x3d_update_refs"))


@pytest.fixture
def x3d_scene(request: pytest.FixtureRequest):
    """``x3d_scene(path_or_text, **limits)`` → Scene; a relative path is relative to the
    test's file, X3D text (starting with ``<``) resolves its URLs against its folder."""
    base = _base(request)

    def load_scene(source, **limits):
        __tracebackhide__ = True
        from x3dtrace.scene import load, loads

        if isinstance(source, str) and source.lstrip().startswith("<"):
            return loads(source, base_dir=base, **limits)
        path = Path(source)
        return load(path if path.is_absolute() else base / path, **limits)

    return load_scene


@pytest.fixture
def x3d_render(request: pytest.FixtureRequest, x3d_scene):
    """``x3d_render(scene, size=(640, 480), spp=1, time=0.0, **options)`` → (h, w, 3)
    float32 linear colour; ``scene`` a Scene, a path (relative to the test's file) or
    X3D text; options are RenderOptions keywords."""

    def render(scene, size=(640, 480), spp: int = 1, time: float = 0.0, **options):
        __tracebackhide__ = True
        from x3dtrace.scene import Scene

        if not isinstance(scene, Scene):
            scene = x3d_scene(scene)
        width, height = size
        return scene.render(int(width), int(height), spp=spp, time=time, **options)

    return render
