"""Pictures and animations: non-empty PNG/GIF files of the requested size, for every view, from
synthetic files and from real tool output when the tools exist; CLI errors are one line, exit 1."""
import numpy as np
import pytest
from conftest import pvpython, viz_cli
from PIL import Image

from granular_viz import animate, network, render


def _check_png(path, size):
    im = Image.open(path)
    assert im.format == "PNG" and im.size == size
    a = np.asarray(im.convert("L"), dtype=float)
    assert a.std() > 5, "picture is blank"
    return a


@pytest.mark.parametrize("view", ["packing", "forces", "current"])
def test_2d_views(synth, tmp_path, view):
    src, _ = synth["run2d"]
    out = tmp_path / f"{view}.png"
    render.render(src, -1, str(out), view=view, width=640, height=480)
    _check_png(out, (640, 480))


def test_default_views_and_first_frame(synth, tmp_path):
    for name, size in (("run2d", (500, 500)), ("empty2d", (500, 400)), ("state2d", (300, 300))):
        src, _ = synth[name]
        out = tmp_path / f"{name}.png"
        render.render(src, 0, str(out), width=size[0], height=size[1])
        _check_png(out, size)


def test_3d_matplotlib(synth, tmp_path):
    src, _ = synth["run3d"]
    out = tmp_path / "f3.png"
    render.render(src, -1, str(out), width=800, height=800)
    _check_png(out, (800, 800))


def test_3d_paraview(synth, tmp_path):
    pvpython()
    src, _ = synth["run3d"]
    out = tmp_path / "pv.png"
    p = viz_cli("render", src, "--engine", "paraview", "--size", "640x520", "--out", out)
    assert p.stdout.strip() == str(out)
    _check_png(out, (640, 520))


def test_periodic_tiling_covers_each_contact(synth):
    """Clipped images of each contact segment add up to exactly one branch vector's length."""
    src, _ = synth["run2d"]
    from granular_analysis import io as gio

    with gio.StateFile(src) as sf:
        fr = sf.frame(-1)
    segs, which = render.periodic_segments(fr)
    poly = network.cell_polygon(fr.edges)
    # clip each segment to the cell in fractional coordinates and sum the inside lengths per contact
    inside = np.zeros(fr.n_contacts)
    for (a, b), k in zip(segs, which):
        sa, sb = network.fractional(np.array([a, b]), fr.edges)
        t0, t1 = 0.0, 1.0
        for d in range(2):
            da = sb[d] - sa[d]
            for bound, sign in ((0.0, 1), (1.0, -1)):
                if abs(da) < 1e-15:
                    if sign * (sa[d] - bound) < 0:
                        t0, t1 = 1, 0
                    continue
                t = (bound - sa[d]) / da
                if sign * da > 0:
                    t0 = max(t0, t)
                else:
                    t1 = min(t1, t)
        if t1 > t0:
            inside[k] += (t1 - t0) * np.linalg.norm(b - a)
    np.testing.assert_allclose(inside, np.linalg.norm(fr.branch(), axis=1), rtol=1e-9)
    assert poly.shape == (4, 2)


def test_real_tool_pictures(tool_files, tmp_path):
    for key, src in tool_files.items():
        out = tmp_path / f"{key}.png"
        viz_cli("render", src, "--size", "400x400", "--out", out)
        _check_png(out, (400, 400))


def test_animation_gif(synth, tmp_path):
    src, exp = synth["run2d"]
    out = tmp_path / "shear.gif"
    p = viz_cli("animate", src, "--out", out, "--size", "400x460", "--fps", "4")
    assert p.stdout.strip() == str(out)
    im = Image.open(out)
    assert im.size == (400, 460) and im.n_frames == exp["T"]
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("L"), dtype=float))
    assert all(f.std() > 5 for f in frames)
    assert np.abs(frames[0] - frames[-1]).mean() > 0.5  # the picture changes over the run


def test_animation_subsampling(synth, tmp_path):
    src, _ = synth["run2d"]
    out = tmp_path / "s.gif"
    animate.animate(src, str(out), every=2, width=300, height=300)
    assert Image.open(out).n_frames == 3  # frames 0, 2, 4


def test_cli_errors_are_one_line(synth, tmp_path):
    state, _ = synth["state2d"]
    run3d, _ = synth["run3d"]
    cases = [
        ("render", state, "--view", "current", "--out", tmp_path / "x.png"),  # no current in the file
        ("render", state, "--frame", "7", "--out", tmp_path / "x.png"),       # frame out of range
        ("render", tmp_path / "missing.h5", "--out", tmp_path / "x.png"),
        ("animate", run3d, "--out", tmp_path / "x.gif"),                      # 3D
        ("animate", state, "--out", tmp_path / "x.avi"),
    ]
    for args in cases:
        p = viz_cli(*args, check=False)
        assert p.returncode == 1, (args, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("granular_viz: "), (args, p.stderr)
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.gif").exists()
    p = viz_cli("render", state, "--size", "12", "--out", tmp_path / "x.png", check=False)
    assert p.returncode == 2


def test_roundoff_forces_are_not_chains(synth, tmp_path):
    """An unjammed state (compact below jamming) has contacts whose balanced forces are round-off:
    they count as no contacts, and the default picture is the packing, not a 'force network'."""
    import shutil

    import h5py

    from granular_analysis import io as gio

    src = tmp_path / "unjammed.h5"
    shutil.copyfile(synth["state2d"][0], src)
    with h5py.File(src, "r+") as f:
        fn = f["connectivity/contacts/normal_force"]
        fn[...] = 1e-16 * np.random.default_rng(1).uniform(size=fn.shape)
    with gio.StateFile(src) as sf:
        fr = sf.frame(-1)
        assert render.default_view(sf, fr) == "packing"
        assert network.contact_count(fr).sum() == 0
