"""Render options are declared once, as :class:`x3dtrace.options.RenderOptions` fields:
the CLI flags of every command that renders a scene, the flatten stage's options and
the cluster's option digest are derived from them (issue #14 item 3, issue #15)."""

import argparse
import dataclasses
import json

import numpy as np
import pytest
from PIL import Image

from tests.conftest import SCENES
from x3dtrace import X3DError
from x3dtrace.cli import build_parser, main
from x3dtrace.commands import options as command_options
from x3dtrace.frame.types import FlattenOptions
from x3dtrace.options import RenderOptions, available_cpus, cli_fields, flag_of, option
from x3dtrace.output import cluster
from x3dtrace.output.sequence import SequenceJob

#: The render flags, from the fields' metadata alone.
GENERATED = {flag_of(f) for f in dataclasses.fields(RenderOptions) if f.metadata["cli"]}

#: Each command's flags that are not RenderOptions fields.
OWN = {
    "render": {"-h", "--help", "--size", "--allow-outside", "-o", "--output", "--time",
               "--alpha", "--pass"},
    "animate": {"-h", "--help", "--size", "--allow-outside", "-o", "--output", "--fps",
                "--start", "--duration", "--frames", "--jobs", "--scheduler", "--shared-path",
                "--resume", "--alpha", "-q", "--quiet", "--timings"},
    "probe": {"-h", "--help", "--size", "--allow-outside", "--pixel", "--field", "--pass",
              "--time", "--json", "-o", "--output"},
    "compare": {"-h", "--help", "--tolerance", "--max-fraction", "--region", "--diff", "--json",
                "--time", "--allow-outside"},
}


def subparsers(parser=None) -> dict[str, argparse.ArgumentParser]:
    parser = parser or build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


# -- the CLI --------------------------------------------------------------------------------
def test_render_flags_are_the_cli_fields():
    assert GENERATED == {"--spp", "--viewpoint", "--tessellation", "--threads",
                         "--seed-splines", "--straighten-horizon", "--texture-mode",
                         "--texture-filter", "--shadows"}          # today's spellings


@pytest.mark.parametrize("command", sorted(OWN))
def test_scene_commands_take_the_generated_flags_plus_their_own(command):
    got = flags(subparsers()[command])
    assert GENERATED <= got
    assert got - GENERATED == OWN[command]


def test_every_cli_field_has_a_flag_with_its_help_choices_and_default():
    parsers = subparsers()
    for command in OWN:
        by_flag = {s: a for a in parsers[command]._actions for s in a.option_strings}
        for f in cli_fields():
            assert f.metadata["help"], f.name
            action = by_flag[flag_of(f)]
            assert action.dest == f.name and action.help
            if f.metadata["choices"] is not None:
                assert tuple(action.choices) == f.metadata["choices"]
            if f.name not in ("spp", "threads"):          # per-command defaults
                assert action.default == f.default, (command, f.name)


def test_every_flag_of_every_command_has_help():
    for command, parser in subparsers().items():
        for action in parser._actions:
            assert action.help, (command, action.option_strings or action.dest)


def test_per_command_defaults_are_kept():
    parsers = subparsers()

    def defaults(command, *argv):
        return parsers[command].parse_args(list(argv))

    assert defaults("render", "s.x3d").spp == 4
    assert defaults("animate", "s.x3d", "-o", "f_%d.png").spp == 4
    assert defaults("animate", "s.x3d", "-o", "f_%d.png").threads is None   # chosen from --jobs
    assert defaults("probe", "s.x3d", "--pixel", "0", "0").spp == 1
    assert defaults("compare", "a.png", "b.png").spp == 1
    assert defaults("bench", "s.x3d").spp == 1
    assert defaults("render", "s.x3d").threads == available_cpus() == RenderOptions().threads
    args = defaults("compare", "a.png", "b.png")
    assert command_options.render_kwargs(args) == {
        f.name: f.default for f in cli_fields() if f.name != "spp"}


@dataclasses.dataclass(frozen=True)
class Extended(RenderOptions):
    """RenderOptions with made-up new options, declared as a new one would be."""

    glow: float = option(0.0, "made-up glow strength (default %(default)s)", type=float)
    glow_mode: str = option("soft", "made-up glow shape", choices=("soft", "hard"))
    glow_fast: bool = option(False, "made-up switch that changes no pixel", pixels=False)
    glow_internal: int = option(3, "made-up option without a flag", cli=False)


def test_a_new_field_shows_up_in_every_scene_command(monkeypatch):
    monkeypatch.setattr(command_options, "RenderOptions", Extended)
    parsers = subparsers()
    for command, own in OWN.items():
        new = flags(parsers[command]) - GENERATED - own
        assert new == {"--glow", "--glow-mode", "--glow-fast"}, command
    args = parsers["render"].parse_args(["s.x3d", "--glow", "0.5", "--glow-mode", "hard",
                                         "--glow-fast"])
    kw = command_options.render_kwargs(args)
    assert (kw["glow"], kw["glow_mode"], kw["glow_fast"]) == (0.5, "hard", True)
    assert "glow_internal" not in kw
    with pytest.raises(SystemExit):
        parsers["render"].parse_args(["s.x3d", "--glow-mode", "spiky"])


def test_a_new_field_is_validated_and_in_the_pixel_options():
    opts = Extended(glow=0.5)
    pixels = opts.pixel_options()
    assert pixels["glow"] == 0.5 and "glow_internal" in pixels and "glow_mode" in pixels
    assert "glow_fast" not in pixels and "threads" not in pixels
    assert opts.flatten_options() == RenderOptions().flatten_options()   # not flatten's
    with pytest.raises(X3DError, match="glow_mode must be one of soft, hard, not 'spiky'"):
        Extended(glow_mode="spiky")


def test_choices_are_checked_when_options_are_made():
    for f in dataclasses.fields(RenderOptions):
        if f.metadata["choices"] is not None:
            for value in f.metadata["choices"]:
                RenderOptions(**{f.name: value})
            with pytest.raises(X3DError, match=f"{f.name} must be one of"):
                RenderOptions(**{f.name: "no-such-value"})


# -- flatten --------------------------------------------------------------------------------
def test_flatten_options_carry_every_shared_field():
    shared = {f.name for f in dataclasses.fields(FlattenOptions)} & \
        {f.name for f in dataclasses.fields(RenderOptions)}
    assert shared >= {"viewpoint", "tessellation", "tolerance_px", "straighten_horizon",
                      "flat_normals", "resource_roots", "texture_mode", "texture_filter",
                      "shadows"}
    changed = dict(viewpoint="V", tessellation=12, tolerance_px=0.3, straighten_horizon=True,
                   flat_normals=True, resource_roots=("/tmp",), texture_mode="replace",
                   texture_filter="xite", shadows="none")
    assert set(changed) == shared
    got = RenderOptions(**changed).flatten_options()
    assert {name: getattr(got, name) for name in shared} == changed
    assert got.max_triangles == FlattenOptions().max_triangles       # flatten's own


# -- the cluster's option digest ------------------------------------------------------------
def digest(spp=1, **options):
    return cluster.options_digest(SequenceJob(SCENES / "spline.x3d", 32, 24, spp=spp,
                                              options=options))


def test_digest_follows_the_pixel_options_only():
    base = digest()
    assert digest(spp=4) != base
    assert digest(threads=1) == digest(threads=8) == base
    assert digest(tile_rays=1024) == base
    assert digest(shadows="x3d") == base                  # the default, spelt out
    changed = dict(viewpoint="V", tessellation=12, tolerance_px=0.3, max_layers=4,
                   seed_splines=True, straighten_horizon=True, kernel="numpy",
                   flat_normals=True, texture_mode="replace", texture_filter="xite",
                   shadows="all")
    pixel_fields = {f.name for f in dataclasses.fields(RenderOptions)
                    if f.metadata["pixels"]} - {"spp", "resource_roots"}
    assert set(changed) == pixel_fields                   # a new pixel option: add it here
    for name, value in changed.items():
        assert digest(**{name: value}) != base, name


# -- render, then compare with the same options ---------------------------------------------
# --spp is always given: its defaults differ (render 4, compare 1, as before compare had it).
@pytest.mark.parametrize("extra", [
    ["--spp", "4", "--shadows", "all", "--texture-mode", "replace"],
    ["--spp", "1", "--tessellation", "8", "--straighten-horizon", "--texture-filter", "xite",
     "--seed-splines", "--threads", "1"],
    ["--spp", "2", "--shadows", "none", "--viewpoint", "top"],
])
def test_render_then_compare_passes_with_the_same_options(tmp_path, capsys, extra):
    scene, png = SCENES / "demo.x3d", tmp_path / "r.png"
    assert main(["render", str(scene), "-o", str(png), "--size", "40x30", *extra]) == 0
    capsys.readouterr()
    status = main(["compare", str(scene), str(png), "--tolerance", "0", "--json", *extra])
    report = json.loads(capsys.readouterr().out)
    assert status == 0 and report["passed"] is True
    assert report["whole"]["max_abs"] == 0
    assert report["spp"] == int(extra[1])


def test_compare_honours_the_render_options(tmp_path, capsys):
    """The options matter on this scene, so compare really renders with them."""
    scene, png = SCENES / "demo.x3d", tmp_path / "r.png"
    extra = ["--spp", "4", "--shadows", "all", "--texture-mode", "replace"]
    assert main(["render", str(scene), "-o", str(png), "--size", "40x30", *extra]) == 0
    plain = tmp_path / "plain.png"
    assert main(["render", str(scene), "-o", str(plain), "--size", "40x30", "--spp", "1"]) == 0
    assert not np.array_equal(np.asarray(Image.open(png)), np.asarray(Image.open(plain)))
    capsys.readouterr()
    assert main(["compare", str(scene), str(png), "--tolerance", "0", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["whole"]["max_abs"] > 0
