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
from x3dtrace.options import (
    CameraOverride,
    RenderOptions,
    available_cpus,
    cli_fields,
    flag_of,
    option,
)
from x3dtrace.output import cluster
from x3dtrace.output.sequence import SequenceJob


def _metadata_flags(options) -> set[str]:
    """The flags the fields' metadata declares, a nested option's fields expanded."""
    out = set()
    for f in dataclasses.fields(options):
        if not f.metadata["cli"]:
            continue
        nested = f.metadata.get("nested")
        out |= _metadata_flags(nested) if nested is not None else {flag_of(f)}
    return out


#: The render flags, from the fields' metadata alone.
GENERATED = _metadata_flags(RenderOptions)
#: The scene options every scene command has: the render flags and --allow-outside.
SCENE = GENERATED | {"--allow-outside"}
#: The global options the CLI adds to every command that does not define them itself.
GLOBAL = {"--debug", "-q", "--quiet", "--json", "--warnings"}

#: Each command's flags that are not scene options.
OWN = {
    "render": {"-h", "--help", "--size", "-o", "--output", "--time", "--alpha", "--pass",
               "--bit-depth", "--quality"} | GLOBAL,
    "animate": {"-h", "--help", "--size", "-o", "--output", "--fps", "--start", "--duration",
                "--frames", "--jobs", "--scheduler", "--shared-path", "--resume", "--alpha",
                "-q", "--quiet", "--timings", "--bit-depth", "--quality"} | GLOBAL,
    "probe": {"-h", "--help", "--size", "--pixel", "--field", "--pass", "--time", "--json",
              "-o", "--output"} | GLOBAL,
    "compare": {"-h", "--help", "--tolerance", "--max-fraction", "--region", "--diff",
                "--side-by-side", "--json", "--time"} | GLOBAL,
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
                         "--texture-filter", "--shadows", "--camera-position",
                         "--camera-orientation", "--fov", "--look-at",
                         "--max-memory"}                              # today's spellings


@pytest.mark.parametrize("command", sorted(OWN))
def test_scene_commands_take_the_generated_flags_plus_their_own(command):
    got = flags(subparsers()[command])
    assert SCENE <= got
    assert got - SCENE == OWN[command]


def scene_group(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """``{flag: action}`` of the parser's "scene options" argument group."""
    (group,) = [g for g in parser._action_groups if g.title == "scene options"]
    return {s: a for a in group._group_actions for s in a.option_strings}


def test_render_compare_probe_animate_share_one_scene_option_set():
    """Issue #15 item 2: the same scene options, in the same group, with the same
    destinations, types, choices and word counts; the defaults too, but for --spp
    (probe: 1, its --pixel follows the centre ray) and --threads (animate: chosen
    from --jobs)."""
    parsers = subparsers()
    groups = {name: scene_group(parsers[name]) for name in ("render", "compare", "probe",
                                                            "animate", "bench")}
    for name, group in groups.items():
        assert set(group) == SCENE, name
    render = groups["render"]
    for name, group in groups.items():
        for flag, action in group.items():
            mine = render[flag]
            assert (action.dest, action.type, action.choices, action.nargs) == \
                (mine.dest, mine.type, mine.choices, mine.nargs), (name, flag)
            if flag not in ("--spp", "--threads"):
                assert action.default == mine.default, (name, flag)
    # render S -o r.png then compare S r.png: compare renders at render's spp.
    assert groups["compare"]["--spp"].default == render["--spp"].default == 4
    assert groups["animate"]["--spp"].default == 4


def test_every_cli_field_has_a_flag_with_its_help_choices_and_default():
    parsers = subparsers()
    for command in OWN:
        by_flag = {s: a for a in parsers[command]._actions for s in a.option_strings}
        fields = [(f, f.name) for f in cli_fields() if not f.metadata["nested"]]
        fields += [(g, f"{f.name}_{g.name}") for f in cli_fields() if f.metadata["nested"]
                   for g in dataclasses.fields(f.metadata["nested"])]
        for f, dest in fields:
            assert f.metadata["help"], f.name
            action = by_flag[flag_of(f)]
            assert action.dest == dest and action.help
            if f.metadata["choices"] is not None:
                assert tuple(action.choices) == f.metadata["choices"]
            if f.metadata["nargs"] is not None:
                assert action.nargs == f.metadata["nargs"]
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
    assert defaults("compare", "a.png", "b.png").spp == 4               # render's
    assert defaults("bench", "s.x3d").spp == 1
    assert defaults("render", "s.x3d").threads == available_cpus() == RenderOptions().threads
    args = defaults("compare", "a.png", "b.png")
    assert command_options.render_kwargs(args) == {
        f.name: f.default for f in cli_fields() if f.name != "spp"}
    assert command_options.render_kwargs(args)["camera"] is None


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
        new = flags(parsers[command]) - SCENE - own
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
                      "shadows", "camera"}
    changed = dict(viewpoint="V", tessellation=12, tolerance_px=0.3, straighten_horizon=True,
                   flat_normals=True, resource_roots=("/tmp",), texture_mode="replace",
                   texture_filter="xite", shadows="none",
                   camera=CameraOverride(position=(1, 2, 3), fov=0.5))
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
                   shadows="all", camera=CameraOverride(fov=0.5))
    pixel_fields = {f.name for f in dataclasses.fields(RenderOptions)
                    if f.metadata["pixels"]} - {"spp", "resource_roots"}
    assert set(changed) == pixel_fields                   # a new pixel option: add it here
    for name, value in changed.items():
        assert digest(**{name: value}) != base, name
    # Each camera value counts; the same override spelt as a dict is the same digest.
    cams = [{"position": (0, 0, 5)}, {"position": (0, 0, 6)}, {"orientation": (0, 1, 0, 1)},
            {"look_at": (1, 0, 0)}, {"fov": 0.5}, {"fov": 0.6}]
    digests = {digest(camera=CameraOverride(**c)) for c in cams}
    assert len(digests) == len(cams) and base not in digests
    assert digest(camera={"fov": 0.5}) == digest(camera=CameraOverride(fov=0.5))
    assert digest(camera=CameraOverride()) == digest(camera=None) == base   # overrides nothing


# -- render, then compare with the same options ---------------------------------------------
@pytest.mark.parametrize("extra", [
    [],                                                    # both defaults: spp 4 each
    ["--spp", "4", "--shadows", "all", "--texture-mode", "replace"],
    ["--spp", "1", "--tessellation", "8", "--straighten-horizon", "--texture-filter", "xite",
     "--seed-splines", "--threads", "1"],
    ["--spp", "2", "--shadows", "none", "--viewpoint", "top"],
    ["--viewpoint", "1", "--fov", "0.5"],
    ["--camera-position", "3", "4", "6", "--look-at", "0", "0.5", "0", "--shadows", "all"],
    ["--viewpoint", "top", "--camera-orientation", "0", "1", "0", "0.3", "--spp", "1"],
])
def test_render_then_compare_passes_with_the_same_options(tmp_path, capsys, extra):
    scene, png = SCENES / "demo.x3d", tmp_path / "r.png"
    assert main(["render", str(scene), "-o", str(png), "--size", "40x30", *extra]) == 0
    capsys.readouterr()
    status = main(["compare", str(scene), str(png), "--tolerance", "0", "--json", *extra])
    report = json.loads(capsys.readouterr().out)
    assert status == 0 and report["passed"] is True
    assert report["whole"]["max_abs"] == 0
    assert report["spp"] == (int(extra[extra.index("--spp") + 1]) if "--spp" in extra else 4)


def test_camera_options_change_the_render_so_compare_really_uses_them(tmp_path, capsys):
    scene, png = SCENES / "demo.x3d", tmp_path / "r.png"
    camera = ["--camera-position", "3", "4", "6", "--look-at", "0", "0.5", "0"]
    assert main(["render", str(scene), "-o", str(png), "--size", "40x30", *camera]) == 0
    capsys.readouterr()
    assert main(["compare", str(scene), str(png), "--tolerance", "0", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["whole"]["max_abs"] > 0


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
