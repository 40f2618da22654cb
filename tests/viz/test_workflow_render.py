"""workflow/rules/render.smk on its own: dry run, then a real run on synthetic files
(pictures, sidecars, an animation), through Debian's snakemake 7.21."""
import shutil
import subprocess

import pytest
from conftest import ROOT
from PIL import Image

SNAKEMAKE = "/usr/bin/snakemake"


def _snakefile(d, files):
    (d / "Snakefile").write_text(
        'config["results_dir"] = "out"\n'
        'config.setdefault("render", {\n'
        f'    "files": {{"s2": "{files["run2d"]}", "s3": {{"path": "{files["run3d"]}", "views": ["forces3d"]}},\n'
        f'              "c2": {{"path": "{files["run2d"]}", "views": ["current"], "frames": [0]}}}},\n'
        f'    "animate": {{"run": "{files["run2d"]}"}}, "size": "320x300", "anim_size": "300x340"}})\n'
        f'include: "{ROOT / "workflow" / "rules" / "render.smk"}"\n')


@pytest.fixture
def wf(synth, tmp_path):
    if not shutil.which(SNAKEMAKE):
        pytest.fail("snakemake missing: scripts/install-deps.sh test installs it")
    _snakefile(tmp_path, {k: v[0] for k, v in synth.items()})
    return tmp_path


def _sm(d, *args):
    return subprocess.run([SNAKEMAKE, "--cores", "2", *args], cwd=d, capture_output=True, text=True, timeout=900)


def test_dry_run_lists_every_target(wf):
    p = _sm(wf, "-n", "render_all")
    assert p.returncode == 0, p.stderr
    out = p.stdout + p.stderr
    for rule, count in (("render_picture", 4), ("render_xdmf", 3), ("render_animation", 1)):
        assert any(line.split()[:2] == [rule, str(count)] for line in out.splitlines()), out


def test_unknown_key_is_refused(wf):
    text = (wf / "Snakefile").read_text().replace('"size": "320x300"', '"sise": "320x300"')
    (wf / "Snakefile").write_text(text)
    p = _sm(wf, "-n", "render_all")
    assert p.returncode != 0 and "unknown config keys" in p.stdout + p.stderr


def test_real_run(wf):
    p = _sm(wf, "render_all")
    assert p.returncode == 0, p.stderr[-3000:]
    r = wf / "out" / "render"
    for name in ("s2.packing.f-1.png", "s2.forces.f-1.png", "c2.current.f0.png", "s3.forces3d.f-1.png"):
        assert Image.open(r / name).size == (320, 300), name
    assert Image.open(r / "run.gif").size == (300, 340)
    for name in ("s2", "s3", "c2"):
        assert (r / f"{name}.xmf").exists() and (r / f"{name}.xmf.h5").exists()
    assert sorted(x.name for x in (r / "logs").iterdir()) == sorted(
        ["c2.current.f0.log", "c2.xdmf.log", "run.gif.log", "s2.forces.f-1.log", "s2.packing.f-1.log",
         "s2.xdmf.log", "s3.forces3d.f-1.log", "s3.xdmf.log"])
