"""The commands' tests run the CLI in this process: one ``run`` fixture for all."""

import signal

import pytest

from x3dtrace import cli


@pytest.fixture
def run(capsys, monkeypatch, tmp_path):
    """``x3dtrace ARGS`` in this process, in tmp_path: (exit status, stdout, stderr)."""
    monkeypatch.setattr(signal, "signal", lambda *a: None)     # keep pytest's handlers
    monkeypatch.chdir(tmp_path)

    def run(*args):
        try:
            rc = cli.main([str(a) for a in args])
        except SystemExit as exc:                               # argparse usage errors
            rc = exc.code
        out, err = capsys.readouterr()
        return rc, out, err
    return run
