"""``--threads`` defaults to the CPUs this process may use (issue #13 item 2): the affinity
mask, capped by a cgroup CPU quota (v2 ``cpu.max``, v1 ``cpu.cfs_quota_us`` /
``cpu.cfs_period_us``), rounded up; ``os.cpu_count()`` where there is no affinity.

The affinity, the CPU count and the cgroup files are fakes: the expected counts are
worked out by hand from them (quota / period, rounded up, then the smaller of that and
the affinity)."""

import os
import re

import pytest

from x3dtrace import options
from x3dtrace.cli import build_parser
from x3dtrace.options import RenderOptions, available_cpus, cgroup_cpu_quota


@pytest.fixture
def cgroup(tmp_path, monkeypatch):
    """An empty fake /sys/fs/cgroup; write files into it to set a quota."""
    monkeypatch.setattr(options, "CGROUP_ROOT", tmp_path)
    (tmp_path / "cpu").mkdir()
    return tmp_path


@pytest.fixture
def affinity(monkeypatch):
    """Set the fake affinity mask to n CPUs (and the machine to 64)."""
    monkeypatch.setattr(os, "cpu_count", lambda: 64)

    def set_cpus(n):
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(n)), raising=False)
    return set_cpus


def v1(root, quota, period):
    (root / "cpu" / "cpu.cfs_quota_us").write_text(f"{quota}\n")
    (root / "cpu" / "cpu.cfs_period_us").write_text(f"{period}\n")


def test_affinity_without_a_quota(cgroup, affinity):
    affinity(8)
    assert cgroup_cpu_quota() is None
    assert available_cpus() == 8                         # not cpu_count's 64


def test_v2_max_is_no_quota(cgroup, affinity):
    affinity(8)
    (cgroup / "cpu.max").write_text("max 100000\n")
    assert cgroup_cpu_quota() is None and available_cpus() == 8


@pytest.mark.parametrize("line, cpus, expected", [
    ("200000 100000", 8, 2),         # 2 CPUs of quota
    ("250000 100000", 8, 3),         # 2.5 rounds up: 3 threads can spend it all
    ("50000 100000", 8, 1),          # half a CPU: still one thread
    ("150000 50000", 8, 3),          # the period is not always 100 ms
    ("400000 100000", 2, 2),         # the affinity is the smaller
])
def test_v2_quota_caps_the_affinity(cgroup, affinity, line, cpus, expected):
    affinity(cpus)
    (cgroup / "cpu.max").write_text(line + "\n")
    quota, period = map(int, line.split())
    assert cgroup_cpu_quota() == pytest.approx(quota / period)
    assert available_cpus() == expected


def test_v1_quota(cgroup, affinity):
    affinity(16)
    v1(cgroup, 300000, 100000)
    assert cgroup_cpu_quota() == pytest.approx(3.0) and available_cpus() == 3


def test_v1_minus_one_is_no_quota(cgroup, affinity):
    affinity(6)
    v1(cgroup, -1, 100000)
    assert cgroup_cpu_quota() is None and available_cpus() == 6


def test_v2_is_read_before_v1_and_max_falls_through_to_v1(cgroup, affinity):
    affinity(16)
    v1(cgroup, 500000, 100000)
    (cgroup / "cpu.max").write_text("300000 100000\n")
    assert available_cpus() == 3
    (cgroup / "cpu.max").write_text("max 100000\n")
    assert available_cpus() == 5


@pytest.mark.parametrize("text", ["", "garbage", "100000", "1 2 3", "0 100000", "100 0"])
def test_unreadable_or_odd_quota_files_are_no_quota(cgroup, affinity, text):
    affinity(4)
    (cgroup / "cpu.max").write_text(text)
    assert cgroup_cpu_quota() is None and available_cpus() == 4


def test_without_affinity_the_cpu_count(cgroup, monkeypatch):
    """macOS and Windows have no sched_getaffinity: os.cpu_count(), still capped."""
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 12)
    assert available_cpus() == 12
    (cgroup / "cpu.max").write_text("400000 100000")
    assert available_cpus() == 4
    monkeypatch.setattr(os, "cpu_count", lambda: None)     # "cannot tell"
    (cgroup / "cpu.max").unlink()
    assert available_cpus() == 1


def test_affinity_error_falls_back_to_the_cpu_count(cgroup, monkeypatch):
    def refuse(pid):
        raise OSError("not allowed")
    monkeypatch.setattr(os, "sched_getaffinity", refuse, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    assert available_cpus() == 3


# -- the option's default -------------------------------------------------------------------------
def subparser(command):
    import argparse

    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices[command]


def test_the_threads_default_is_the_available_cpus_and_the_help_says_so():
    here = available_cpus()              # the real machine's, as at import
    assert RenderOptions().threads == here
    argv = {"render": ["s.x3d"], "probe": ["s.x3d", "--pixel", "0", "0"],
            "compare": ["a.png", "b.png"], "bench": ["s.x3d"]}
    for command, words in argv.items():
        parser = subparser(command)
        args = parser.parse_args(words)
        assert args.threads == here, command
        text = " ".join(parser.format_help().split())
        assert re.search(rf"default: the CPUs this process may use \({here} here\)", text), \
            command


def test_threads_flag_overrides_the_default():
    assert subparser("render").parse_args(["s.x3d", "--threads", "7"]).threads == 7
    with pytest.raises(SystemExit):
        subparser("render").parse_args(["s.x3d", "--threads", "0"])
