"""Shared fixtures: the course scenes in ../shared (skipped when absent) and
small inline scenes."""

from __future__ import annotations

import signal
import struct
import warnings
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"
SHARED = ROOT.parent / "shared"
COURSE = SHARED / "scenes" / "renderizador"

requires_shared = pytest.mark.skipif(
    not (COURSE / "3D").is_dir(),
    reason=f"the course scenes are not here ({COURSE}): they live beside the project in "
           "../shared, which a fresh clone of x3dtrace alone does not have")


def pytest_configure(config):
    """Ctrl-C behaves as in a terminal even when the suite runs as a background job:
    a non-interactive shell starts background commands with SIGINT ignored, which
    every child process inherits (Python then installs no KeyboardInterrupt handler),
    and the tests of interrupted renders would see a render that cannot be stopped."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def course(path: str) -> Path:
    return COURSE / "3D" / path


def x3d(body: str, version: str = "3.3", head: str = "") -> str:
    """A complete X3D document around ``body`` (the Scene's content)."""
    return (f'<?xml version="1.0" encoding="UTF-8"?><X3D version="{version}">{head}'
            f"<Scene>{body}</Scene></X3D>")


@pytest.fixture
def quiet():
    """Silence X3D warnings in a test that is not about them."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def png_header_only(width: int, height: int) -> bytes:
    """A valid PNG signature and IHDR declaring width × height RGB pixels, then a tiny
    IDAT: what a decompression bomb looks like from its header."""
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b""))
